// A time budget handed to a resumable step(budget) machine. algo/ has no clock: the caller
// passes a stopwatch function, so the same code runs on any board and in host tools.
#pragma once
#include <cstdint>

namespace magpie {

struct Budget {
  using NowFn = std::uint64_t (*)(const void* ctx);
  NowFn now = nullptr;
  const void* ctx = nullptr;
  std::uint64_t deadline_us = 0;

  bool expired() const { return now != nullptr && now(ctx) >= deadline_us; }
  static Budget unlimited() { return Budget{}; }
};

// A resumable computation: step() does a bounded slice of work and says where it stands.
enum class StepState { running, done, failed };

// A step() body: unit() until done() or the budget's deadline (at least one unit when not
// done), the time taken by the budget's clock added to `us` (nothing without a clock).
template <class Done, class Unit>
StepState run_units(const Budget& budget, double& us, Done&& done, Unit&& unit) {
  const std::uint64_t t0 = budget.now ? budget.now(budget.ctx) : 0;
  std::uint64_t t1 = t0;
  while (!done()) {
    unit();
    t1 = budget.now ? budget.now(budget.ctx) : 0;
    if (budget.now && t1 >= budget.deadline_us) break;
  }
  us += static_cast<double>(t1 - t0);
  return done() ? StepState::done : StepState::running;
}

}  // namespace magpie
