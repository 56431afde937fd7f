// An in-memory byte stream: tests and `--script` push input and read what the console wrote.
// Both buffers are reserved up front so the control loop never allocates through it.
#pragma once
#include <string>

#include "hal/serial.hpp"

namespace magpie::hal {

class MemorySerial : public SerialPort {
 public:
  explicit MemorySerial(std::size_t capacity = 1 << 20) {
    in_.reserve(capacity);
    out_.reserve(capacity);
  }
  void push(std::string_view bytes) { in_.append(bytes); }
  void close_input() { closed_ = true; }
  std::string take_output() {
    std::string s = out_;
    out_.clear();
    return s;
  }
  const std::string& output() const { return out_; }
  std::size_t unread() const { return in_.size() - pos_; }

  Result<std::size_t> read(void* buf, std::size_t max) override;
  Result<std::size_t> write(const void* buf, std::size_t n) override;
  bool at_eof() const override { return closed_ && pos_ == in_.size(); }

 private:
  std::string in_, out_;
  std::size_t pos_ = 0;
  bool closed_ = false;
};

}  // namespace magpie::hal
