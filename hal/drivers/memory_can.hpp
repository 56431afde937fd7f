// An in-process CAN bus between two ends (the emulator's drives and the firmware): what one
// end sends, the other receives, in order. Fixed queues; each end's run() moves a bounded
// number of frames out to the peer and delivers a bounded number received.
#pragma once
#include "hal/can.hpp"
#include "hal/drivers/can_queue.hpp"

namespace magpie::hal {

class MemoryCanEnd : public CanBus {
 public:
  static constexpr int kQueue = 128;
  Status send(const CanFrame& f) override { return queue_frame(tx_, f, "in-process"); }
  Status subscribe(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) override {
    return subscribers_.add(filter, mask, handler, ctx);
  }
  void run(int max_tx, int max_rx) override;
  CanCounters counters() const override { return counters_; }

 private:
  friend class MemoryCanLink;
  MemoryCanEnd* peer_ = nullptr;
  CanFrameRing<kQueue> tx_, rx_;
  CanSubscribers subscribers_;
  CanCounters counters_;
};

class MemoryCanLink {
 public:
  MemoryCanLink() {
    a_.peer_ = &b_;
    b_.peer_ = &a_;
  }
  MemoryCanLink(const MemoryCanLink&) = delete;
  MemoryCanLink& operator=(const MemoryCanLink&) = delete;
  MemoryCanEnd& a() { return a_; }
  MemoryCanEnd& b() { return b_; }

 private:
  MemoryCanEnd a_, b_;
};

}  // namespace magpie::hal
