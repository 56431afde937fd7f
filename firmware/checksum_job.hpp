// A trivial background job: CRC-32 of a large buffer in slices. It exercises the job slot the
// way modeling and planning use it (step(budget) until done) and checks the job arena.
#pragma once
#include <cstdint>
#include <span>

#include "firmware/scheduler.hpp"

namespace magpie::fw {

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* p, std::size_t n);

class ChecksumJob : public BackgroundJob {
 public:
  // With fill_pattern the job first writes pattern_byte(i) into each chunk it checks, so the
  // caller does not spend its own (console) budget preparing the buffer.
  void start(std::span<std::uint8_t> data, bool fill_pattern);
  static std::uint8_t pattern_byte(std::size_t i) { return static_cast<std::uint8_t>((i * 2654435761u) >> 24); }
  const char* name() const override { return "checksum"; }
  bool step(std::uint32_t budget_us, const hal::Clock& clock) override;
  bool done() const { return pos_ == data_.size(); }
  double progress() const { return data_.empty() ? 1.0 : static_cast<double>(pos_) / data_.size(); }
  std::uint32_t crc() const { return ~crc_; }
  std::uint32_t slices() const { return slices_; }

 private:
  std::span<std::uint8_t> data_;
  bool fill_ = false;
  std::size_t pos_ = 0;
  std::uint32_t crc_ = 0xffffffffu;
  std::uint32_t slices_ = 0;
};

}  // namespace magpie::fw
