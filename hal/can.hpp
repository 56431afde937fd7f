#pragma once
#include <cstdint>

#include "algo/core/result.hpp"

namespace magpie::hal {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit unless extended
  std::uint8_t dlc = 0;
  std::uint8_t data[8] = {};
  bool extended = false;
  bool rtr = false;
};

struct CanCounters {
  std::uint32_t tx = 0, rx = 0, tx_dropped = 0, rx_dropped = 0, errors = 0;
};

using CanHandler = void (*)(void* ctx, const CanFrame& frame);

// Transport only; protocols (CANopen, the console over CAN) sit on top.
class CanBus {
 public:
  virtual ~CanBus() = default;
  virtual Status send(const CanFrame& f) = 0;  // queued; Err::busy when the TX queue is full
  // Deliver frames with (id & mask) == (filter & mask) to handler. Err::pool_exhausted when full.
  virtual Status subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) = 0;
  // Bounded work per tick: move at most max_tx queued frames out and max_rx received ones in.
  virtual void run(int max_tx, int max_rx) = 0;
  virtual CanCounters counters() const = 0;
};

}  // namespace magpie::hal
