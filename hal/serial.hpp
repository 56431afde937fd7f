#pragma once
#include <cstddef>

#include "algo/core/result.hpp"

namespace magpie::hal {

// A byte stream (stdio, a termios tty, a pty). Non-blocking: read returns 0 when nothing is
// waiting; Err::io when the peer has gone (e.g. EIO on a pty master after the client closed).
class SerialPort {
 public:
  virtual ~SerialPort() = default;
  virtual Result<std::size_t> read(void* buf, std::size_t max) = 0;
  virtual Result<std::size_t> write(const void* buf, std::size_t n) = 0;
  virtual bool at_eof() const = 0;
  // True once each time a client (re)connects, for ports that can tell (a pty); the console
  // greets it with the banner.
  virtual bool take_connect_event() { return false; }
};

}  // namespace magpie::hal
