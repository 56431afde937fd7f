#include "hal/drivers/memory_serial.hpp"

#include <algorithm>
#include <cstring>

namespace magpie::hal {

Result<std::size_t> MemorySerial::read(void* buf, std::size_t max) {
  const std::size_t n = std::min(max, in_.size() - pos_);
  std::memcpy(buf, in_.data() + pos_, n);
  pos_ += n;
  if (pos_ == in_.size() && pos_ > 0 && in_.capacity() > 0) {
    in_.clear();  // keeps capacity: no allocation on the next push of similar size
    pos_ = 0;
  }
  return n;
}

Result<std::size_t> MemorySerial::write(const void* buf, std::size_t n) {
  if (out_.size() + n > out_.capacity()) return Error::make(Err::io, "memory serial output full");
  out_.append(static_cast<const char*>(buf), n);
  return n;
}

}  // namespace magpie::hal
