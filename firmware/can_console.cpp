#include "firmware/can_console.hpp"

#include <algorithm>

namespace magpie::fw {

Status CanConsolePort::start() { return bus_.subscribe(ids_.from_host, 0x1FFFFFFFu, &CanConsolePort::on_frame, this); }

void CanConsolePort::on_frame(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<CanConsolePort*>(ctx);
  if (f.extended || f.rtr) return;  // not the console's frame layout
  if (f.dlc == 0) {
    self->hello_ = true;
    return;
  }
  for (int i = 0; i < f.dlc; ++i) {
    if (self->rx_len_ == kRxBytes) {
      ++self->rx_dropped_;  // the console is behind: the line these bytes belong to is lost
      continue;
    }
    self->rx_[(self->rx_head_ + self->rx_len_) % kRxBytes] = static_cast<char>(f.data[i]);
    ++self->rx_len_;
  }
}

bool CanConsolePort::take_connect_event() {
  const bool h = hello_;
  hello_ = false;
  return h;
}

Result<std::size_t> CanConsolePort::read(void* buf, std::size_t max) {
  pump();
  auto* out = static_cast<char*>(buf);
  const std::size_t n = std::min(max, rx_len_);
  for (std::size_t i = 0; i < n; ++i) out[i] = rx_[(rx_head_ + i) % kRxBytes];
  rx_head_ = (rx_head_ + n) % kRxBytes;
  rx_len_ -= n;
  return n;
}

Result<std::size_t> CanConsolePort::write(const void* buf, std::size_t n) {
  const auto* in = static_cast<const char*>(buf);
  const std::size_t take = std::min(n, kTxBytes - tx_len_);
  for (std::size_t i = 0; i < take; ++i) tx_[(tx_head_ + tx_len_ + i) % kTxBytes] = in[i];
  tx_len_ += take;
  pump();
  return take;
}

void CanConsolePort::pump() {
  while (tx_len_ > 0) {
    hal::CanFrame f;
    f.id = ids_.to_host;
    f.dlc = static_cast<std::uint8_t>(std::min<std::size_t>(8, tx_len_));
    for (int i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(tx_[(tx_head_ + i) % kTxBytes]);
    if (!bus_.send(f)) return;  // the bus queue is full: the rest leaves on a later tick
    tx_head_ = (tx_head_ + f.dlc) % kTxBytes;
    tx_len_ -= f.dlc;
  }
}

}  // namespace magpie::fw
