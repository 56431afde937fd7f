#include "firmware/checksum_job.hpp"

namespace magpie::fw {

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return crc;
}

void ChecksumJob::start(std::span<std::uint8_t> data, bool fill_pattern) {
  data_ = data;
  fill_ = fill_pattern;
  pos_ = 0;
  crc_ = 0xffffffffu;
  slices_ = 0;
}

bool ChecksumJob::step(std::uint32_t budget_us, const hal::Clock& clock) {
  const std::uint64_t t0 = clock.stopwatch_us();
  constexpr std::size_t kChunk = 4096;  // ~20 us of work: the budget is checked between chunks
  ++slices_;
  while (pos_ < data_.size()) {
    const std::size_t n = data_.size() - pos_ < kChunk ? data_.size() - pos_ : kChunk;
    if (fill_) {
      for (std::size_t i = pos_; i < pos_ + n; ++i) data_[i] = pattern_byte(i);
    }
    crc_ = crc32_update(crc_, data_.data() + pos_, n);
    pos_ += n;
    if (clock.stopwatch_us() - t0 >= budget_us) break;
  }
  return done();
}

}  // namespace magpie::fw
