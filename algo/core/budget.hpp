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

}  // namespace magpie
