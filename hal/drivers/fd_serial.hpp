// Byte streams over file descriptors: stdin/stdout, and a pseudo-terminal whose slave a
// console client opens (tests use it exactly like a USB serial adapter).
#pragma once
#include <string>

#include "hal/serial.hpp"

namespace magpie::hal {

class FdSerial : public SerialPort {
 public:
  FdSerial(int read_fd, int write_fd) : rfd_(read_fd), wfd_(write_fd) {}
  Result<std::size_t> read(void* buf, std::size_t max) override;
  Result<std::size_t> write(const void* buf, std::size_t n) override;
  bool at_eof() const override { return eof_; }

 protected:
  int rfd_, wfd_;
  bool eof_ = false;
  bool eio_is_hangup_ = false;  // pty master: EIO means the client closed, not the end
};

// Opens a pty pair and puts the slave in raw mode at once (a new pty echoes). While no client
// has the slave open the master reports POLLHUP (and EIO on read); the end of a hang-up is a
// connect event, so each new client gets the banner.
class PtySerial : public FdSerial {
 public:
  static Result<PtySerial*> open_new(PtySerial* storage);
  PtySerial() : FdSerial(-1, -1) {}
  ~PtySerial() override;
  const char* slave_path() const { return slave_path_; }
  bool at_eof() const override { return false; }
  bool take_connect_event() override;
  Result<std::size_t> write(const void* buf, std::size_t n) override;

 private:
  bool client_present() const;
  char slave_path_[64] = {};
  bool connected_ = false;
};

}  // namespace magpie::hal
