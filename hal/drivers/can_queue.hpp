// The fixed-capacity pieces every CAN transport needs: a transmit ring and the subscriber table.
#pragma once
#include <cstdint>

#include "hal/can.hpp"

namespace magpie::hal {

template <int N>
class CanFrameRing {
 public:
  bool push(const CanFrame& f) {
    if (len_ == N) return false;
    frames_[(head_ + len_) % N] = f;
    ++len_;
    return true;
  }
  const CanFrame& front() const { return frames_[head_]; }
  void pop() {
    head_ = (head_ + 1) % N;
    --len_;
  }
  int size() const { return len_; }
  bool empty() const { return len_ == 0; }
  bool full() const { return len_ == N; }

 private:
  CanFrame frames_[N];
  int head_ = 0, len_ = 0;
};

class CanSubscribers {
 public:
  static constexpr int kMax = 8;
  Status add(std::uint32_t filter, std::uint32_t mask, CanHandler handler, void* ctx) {
    if (count_ == kMax) return Error::make(Err::pool_exhausted, "pool 'can subscriptions' exhausted (%d)", kMax);
    subs_[count_++] = Subscription{filter, mask, handler, ctx};
    return {};
  }
  void deliver(const CanFrame& f) const {
    for (int i = 0; i < count_; ++i)
      if ((f.id & subs_[i].mask) == (subs_[i].filter & subs_[i].mask)) subs_[i].handler(subs_[i].ctx, f);
  }

 private:
  struct Subscription {
    std::uint32_t filter, mask;
    CanHandler handler;
    void* ctx;
  };
  Subscription subs_[kMax] = {};
  int count_ = 0;
};

// Queues f on ring, or says the queue is full (busy: the caller keeps the frame and tries on a
// later tick, or drops it and counts that itself).
template <int N>
Status queue_frame(CanFrameRing<N>& ring, const CanFrame& f, const char* transport) {
  if (f.dlc > 8) return Error::make(Err::bad_argument, "can: dlc %d over 8", f.dlc);
  if (!ring.push(f)) return Error::make(Err::busy, "can: %s transmit queue full (%d frames)", transport, N);
  return {};
}

}  // namespace magpie::hal
