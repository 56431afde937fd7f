// The console over CAN: the same command lines as the serial console, carried as a byte stream
// in CAN frames (tools/can/magpie.dbc). The host sends line bytes in frames on `from_host`,
// 1-8 bytes each, in order; the robot answers on `to_host` the same way. A frame with no data
// on `from_host` says a client has (re)joined: the console greets it with its banner.
// Real-time bytes (! ? ~) work as on a serial line: they are bytes of the stream.
#pragma once
#include <cstddef>
#include <cstdint>

#include "hal/can.hpp"
#include "hal/serial.hpp"

namespace magpie::fw {

struct CanConsoleIds {
  // Clear of the CANopen ranges the drives use (NMT, SYNC, EMCY, PDOs, SDOs, heartbeats:
  // 0x000-0x77F for nodes 1-127).
  std::uint32_t from_host = 0x7E0;
  std::uint32_t to_host = 0x7E8;
};

class CanConsolePort : public hal::SerialPort {
 public:
  static constexpr std::size_t kRxBytes = 2048;
  // Replies queue here and leave as the bus takes frames, a few per tick: a long reply (`help`)
  // must not be cut where the bus's own queue fills.
  static constexpr std::size_t kTxBytes = 16384;

  CanConsolePort(hal::CanBus& bus, CanConsoleIds ids) : bus_(bus), ids_(ids) {}
  Status start();  // subscribes to from_host

  Result<std::size_t> read(void* buf, std::size_t max) override;
  Result<std::size_t> write(const void* buf, std::size_t n) override;
  bool at_eof() const override { return false; }
  bool take_connect_event() override;

  std::uint32_t rx_dropped() const { return rx_dropped_; }
  std::size_t tx_pending() const { return tx_len_; }
  // Moves queued reply bytes into frames while the bus accepts them.
  void pump();

 private:
  static void on_frame(void* ctx, const hal::CanFrame& f);

  hal::CanBus& bus_;
  CanConsoleIds ids_;
  char rx_[kRxBytes] = {};
  std::size_t rx_head_ = 0, rx_len_ = 0;
  std::uint32_t rx_dropped_ = 0;
  char tx_[kTxBytes] = {};
  std::size_t tx_head_ = 0, tx_len_ = 0;
  bool hello_ = false;
};

}  // namespace magpie::fw
