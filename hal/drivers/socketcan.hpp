// SocketCAN (Linux AF_CAN raw sockets): the real robot's CAN transport, e.g. `can0` of a
// CAN hat or a gs_usb adapter. Compiled everywhere; open() says plainly when the kernel has
// no AF_CAN (as on the build machines) or the interface does not exist.
#pragma once
#include "hal/can.hpp"
#include "hal/drivers/can_queue.hpp"

namespace magpie::hal {

class SocketCanBus : public CanBus {
 public:
  static constexpr int kTxQueue = 64;

  SocketCanBus() = default;
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  // Binds a non-blocking raw socket to the interface (every frame; filtering is ours).
  Status open(const char* ifname);
  bool is_open() const { return fd_ >= 0; }

  Status send(const CanFrame& f) override;
  Status subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) override;
  void run(int max_tx, int max_rx) override;
  CanCounters counters() const override { return counters_; }

 private:
  int fd_ = -1;
  CanCounters counters_;
  CanFrameRing<kTxQueue> tx_;
  CanSubscribers subscribers_;
};

}  // namespace magpie::hal
