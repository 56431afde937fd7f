#include "hal/drivers/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace magpie::hal {

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

Status SocketCanBus::open(const char* ifname) {
  if (fd_ >= 0) return Error::make(Err::busy, "socketcan: already open");
  if (std::strlen(ifname) >= IFNAMSIZ) return Error::make(Err::bad_argument, "socketcan: interface name '%s' too long", ifname);
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT)
      return Error::make(Err::hardware, "socketcan: this kernel has no AF_CAN (%s); use slcan", std::strerror(errno));
    return Error::make(Err::io, "socketcan: socket: %s", std::strerror(errno));
  }
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    ::close(fd);
    return Error::make(Err::not_found, "socketcan: no CAN interface '%s' (%s)", ifname, std::strerror(e));
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd);
    return Error::make(Err::io, "socketcan: bind %s: %s", ifname, std::strerror(e));
  }
  fd_ = fd;
  return {};
}

Status SocketCanBus::send(const CanFrame& f) {
  if (fd_ < 0) return Error::make(Err::io, "socketcan: not open");
  return queue_frame(tx_, f, "socketcan");
}

Status SocketCanBus::subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) {
  return subscribers_.add(filter, mask, handler, ctx);
}

void SocketCanBus::run(int max_tx, int max_rx) {
  if (fd_ < 0) return;
  for (int i = 0; i < max_tx && !tx_.empty(); ++i) {
    const CanFrame& f = tx_.front();
    can_frame k{};
    k.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
    if (f.rtr) k.can_id |= CAN_RTR_FLAG;
    k.len = f.dlc;
    std::memcpy(k.data, f.data, f.dlc);
    const ssize_t w = ::write(fd_, &k, sizeof k);
    if (w < 0 && (errno == EAGAIN || errno == ENOBUFS)) break;  // the driver's queue is full: later
    if (w == static_cast<ssize_t>(sizeof k))
      ++counters_.tx;
    else
      ++counters_.errors;
    tx_.pop();
  }
  for (int i = 0; i < max_rx; ++i) {
    can_frame k{};
    const ssize_t r = ::read(fd_, &k, sizeof k);
    if (r < 0) {
      if (errno != EAGAIN && errno != EINTR) ++counters_.errors;
      break;
    }
    if (r != static_cast<ssize_t>(sizeof k) || (k.can_id & CAN_ERR_FLAG) || k.len > 8) {
      ++counters_.errors;
      continue;
    }
    CanFrame f;
    f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
    f.rtr = (k.can_id & CAN_RTR_FLAG) != 0;
    f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    f.dlc = k.len;
    std::memcpy(f.data, k.data, k.len);
    ++counters_.rx;
    subscribers_.deliver(f);
  }
}

}  // namespace magpie::hal
