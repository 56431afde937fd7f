#pragma once
#include <cstdint>

namespace magpie::hal {

// Board time. On the emulator it is simulated: sleep_until() advances the world instead of
// waiting, so tests run faster than real time and never sleep on the wall clock.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::uint64_t now_us() const = 0;
  // Wait until board time reaches t_us (returns at once if already past).
  virtual void sleep_until_us(std::uint64_t t_us) = 0;
  // Monotonic CPU-side stopwatch for measuring how long code ran (task stats, job slices).
  virtual std::uint64_t stopwatch_us() const = 0;
};

}  // namespace magpie::hal
