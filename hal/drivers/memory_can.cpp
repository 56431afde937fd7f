#include "hal/drivers/memory_can.hpp"

namespace magpie::hal {

void MemoryCanEnd::run(int max_tx, int max_rx) {
  for (int i = 0; i < max_tx && !tx_.empty(); ++i) {
    if (peer_->rx_.push(tx_.front()))
      ++counters_.tx;
    else
      ++peer_->counters_.rx_dropped;  // the peer is not reading: its receive queue overflowed
    tx_.pop();
  }
  for (int i = 0; i < max_rx && !rx_.empty(); ++i) {
    const CanFrame f = rx_.front();
    rx_.pop();
    ++counters_.rx;
    subscribers_.deliver(f);
  }
}

}  // namespace magpie::hal
