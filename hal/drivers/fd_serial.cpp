#include "hal/drivers/fd_serial.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace magpie::hal {

Result<std::size_t> FdSerial::read(void* buf, std::size_t max) {
  if (eof_ || rfd_ < 0) return std::size_t{0};
  pollfd p{rfd_, POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0) return std::size_t{0};
  const ssize_t n = ::read(rfd_, buf, max);
  if (n > 0) return static_cast<std::size_t>(n);
  if (n == 0) {
    eof_ = true;
    return std::size_t{0};
  }
  if (errno == EAGAIN || errno == EINTR) return std::size_t{0};
  if (errno == EIO && eio_is_hangup_) return std::size_t{0};
  return Error::make(Err::io, "serial read: %s", std::strerror(errno));
}

Result<std::size_t> FdSerial::write(const void* buf, std::size_t n) {
  if (wfd_ < 0) return Error::make(Err::io, "serial port closed");
  // Wait a little for room rather than drop output; a client that never reads loses lines.
  for (int tries = 0; tries < 50; ++tries) {
    const ssize_t w = ::write(wfd_, buf, n);
    if (w >= 0) return static_cast<std::size_t>(w);
    if (errno != EAGAIN && errno != EINTR) return Error::make(Err::io, "serial write: %s", std::strerror(errno));
    pollfd p{wfd_, POLLOUT, 0};
    ::poll(&p, 1, 1);
  }
  return std::size_t{0};
}

Result<PtySerial*> PtySerial::open_new(PtySerial* s) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (master < 0) return Error::make(Err::io, "posix_openpt: %s", std::strerror(errno));
  if (::grantpt(master) != 0 || ::unlockpt(master) != 0) {
    ::close(master);
    return Error::make(Err::io, "pty unlock: %s", std::strerror(errno));
  }
  const char* name = ::ptsname(master);
  if (name == nullptr) {
    ::close(master);
    return Error::make(Err::io, "ptsname failed");
  }
  std::snprintf(s->slave_path_, sizeof s->slave_path_, "%s", name);
  const int slave = ::open(s->slave_path_, O_RDWR | O_NOCTTY);
  if (slave < 0) {
    ::close(master);
    return Error::make(Err::io, "open %s: %s", s->slave_path_, std::strerror(errno));
  }
  termios t;
  if (::tcgetattr(slave, &t) == 0) {
    ::cfmakeraw(&t);
    ::tcsetattr(slave, TCSANOW, &t);  // kept by the tty while the master stays open
  }
  ::close(slave);
  s->rfd_ = s->wfd_ = master;
  s->eio_is_hangup_ = true;
  return s;
}

PtySerial::~PtySerial() {
  if (rfd_ >= 0) ::close(rfd_);
}

bool PtySerial::client_present() const {
  pollfd p{rfd_, POLLIN, 0};
  return ::poll(&p, 1, 0) >= 0 && (p.revents & POLLHUP) == 0;
}

bool PtySerial::take_connect_event() {
  const bool now = client_present();
  const bool edge = now && !connected_;
  connected_ = now;
  return edge;
}

Result<std::size_t> PtySerial::write(const void* buf, std::size_t n) {
  // Nobody listening: output is discarded rather than left to fill the pty buffer.
  if (!client_present()) return n;
  return FdSerial::write(buf, n);
}

}  // namespace magpie::hal
