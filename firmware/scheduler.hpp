// The cooperative loop (after ArduPilot's AP_Scheduler and Klipper's sched.c): one constant
// task table, validated at init; each tick runs the due tasks whose budget fits in what is left,
// then gives the rest of the tick to the background job, then waits for the next tick.
#pragma once
#include <cstdint>
#include <span>

#include "algo/core/result.hpp"
#include "hal/clock.hpp"

namespace magpie::fw {

struct TaskSpec {
  const char* name;
  std::uint16_t rate_hz;
  std::uint32_t budget_us;
  std::uint8_t priority;  // 0 runs first; the table is sorted by it
  void (*run)(void* ctx);
};

struct TaskStats {
  std::uint32_t runs = 0;
  std::uint32_t overruns = 0;  // ran past its budget
  std::uint32_t slips = 0;     // ran a tick or more after it was due
  std::uint32_t max_us = 0;
  std::uint64_t total_us = 0;
  std::uint64_t next_due_us = 0;
  std::uint32_t last_us = 0;
  std::uint32_t mean_us() const { return runs ? static_cast<std::uint32_t>(total_us / runs) : 0; }
};

// The background slot: a long computation stepped with what is left of each tick.
class BackgroundJob {
 public:
  virtual ~BackgroundJob() = default;
  virtual const char* name() const = 0;
  // Do at most budget_us of work (measured by the given stopwatch); true when finished.
  virtual bool step(std::uint32_t budget_us, const hal::Clock& clock) = 0;
};

struct OverrunReport {
  const char* task;
  std::uint32_t measured_us;
  std::uint32_t allowed_us;
};
using OverrunFn = void (*)(void* ctx, const OverrunReport& r);

constexpr int kMaxTasks = 16;

class Scheduler {
 public:
  Status init(std::span<const TaskSpec> table, std::uint32_t tick_hz, std::uint32_t job_slice_us, hal::Clock& clock,
              void* task_ctx);
  void set_overrun_handler(OverrunFn fn, void* ctx) { on_overrun_ = fn; overrun_ctx_ = ctx; }
  void set_job(BackgroundJob* job) { job_ = job; }
  BackgroundJob* job() const { return job_; }

  // One tick: due tasks, background slice, then sleep until the next tick boundary.
  void tick();

  std::span<const TaskSpec> tasks() const { return table_; }
  const TaskStats& stats(std::size_t i) const { return stats_[i]; }
  std::uint64_t ticks() const { return ticks_; }
  std::uint32_t tick_us() const { return tick_us_; }
  std::uint64_t job_us() const { return job_us_; }
  std::uint32_t loop_max_us() const { return loop_max_us_; }
  // Ticks whose tasks and job slice together took longer than the tick: the next tick's tasks
  // then start late (a background job that overruns its slice does this).
  std::uint64_t long_ticks() const { return long_ticks_; }
  void reset_stats();

 private:
  std::span<const TaskSpec> table_;
  TaskStats stats_[kMaxTasks];
  hal::Clock* clock_ = nullptr;
  void* task_ctx_ = nullptr;
  BackgroundJob* job_ = nullptr;
  OverrunFn on_overrun_ = nullptr;
  void* overrun_ctx_ = nullptr;
  std::uint32_t tick_us_ = 0;
  std::uint32_t job_slice_us_ = 0;
  std::uint64_t next_tick_us_ = 0;
  std::uint64_t ticks_ = 0;
  std::uint64_t job_us_ = 0;
  std::uint32_t loop_max_us_ = 0;
  std::uint64_t long_ticks_ = 0;
};

// Checks a task table: names unique and non-empty, rates dividing the tick rate, budgets
// within one tick, sorted by priority. The message names the offending task.
Status validate_task_table(std::span<const TaskSpec> table, std::uint32_t tick_hz);

}  // namespace magpie::fw
