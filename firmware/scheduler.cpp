#include "firmware/scheduler.hpp"

#include <cstring>

namespace magpie::fw {

Status validate_task_table(std::span<const TaskSpec> table, std::uint32_t tick_hz) {
  if (tick_hz == 0 || tick_hz > 10000) return Error::make(Err::config, "tick rate %u Hz out of range", tick_hz);
  if (table.empty() || table.size() > kMaxTasks)
    return Error::make(Err::config, "task table has %zu tasks (1..%d allowed)", table.size(), kMaxTasks);
  const std::uint32_t tick_us = 1000000u / tick_hz;
  std::uint32_t total_budget = 0;
  for (std::size_t i = 0; i < table.size(); ++i) {
    const TaskSpec& t = table[i];
    if (t.name == nullptr || t.name[0] == '\0') return Error::make(Err::config, "task %zu has no name", i);
    if (t.run == nullptr) return Error::make(Err::config, "task '%s' has no function", t.name);
    if (t.rate_hz == 0 || t.rate_hz > tick_hz || tick_hz % t.rate_hz != 0)
      return Error::make(Err::config, "task '%s': rate %u Hz does not divide the %u Hz tick", t.name, t.rate_hz,
                         tick_hz);
    if (t.budget_us == 0 || t.budget_us > tick_us)
      return Error::make(Err::config, "task '%s': budget %u us not within one %u us tick", t.name, t.budget_us, tick_us);
    if (i > 0 && t.priority < table[i - 1].priority)
      return Error::make(Err::config, "task '%s' is out of priority order", t.name);
    for (std::size_t k = 0; k < i; ++k)
      if (std::strcmp(table[k].name, t.name) == 0) return Error::make(Err::config, "task name '%s' repeated", t.name);
    total_budget += t.budget_us;
  }
  if (total_budget > tick_us)
    return Error::make(Err::config, "task budgets add up to %u us, over the %u us tick", total_budget, tick_us);
  return {};
}

Status Scheduler::init(std::span<const TaskSpec> table, std::uint32_t tick_hz, std::uint32_t job_slice_us,
                       hal::Clock& clock, void* task_ctx) {
  MAGPIE_TRY(validate_task_table(table, tick_hz));
  table_ = table;
  clock_ = &clock;
  task_ctx_ = task_ctx;
  tick_us_ = 1000000u / tick_hz;
  job_slice_us_ = job_slice_us;
  next_tick_us_ = clock.now_us();
  reset_stats();
  for (std::size_t i = 0; i < table_.size(); ++i) stats_[i].next_due_us = next_tick_us_;
  return {};
}

void Scheduler::reset_stats() {
  for (std::size_t i = 0; i < table_.size(); ++i) {
    const std::uint64_t due = stats_[i].next_due_us;
    stats_[i] = TaskStats{};
    stats_[i].next_due_us = due;
  }
  ticks_ = 0;
  job_us_ = 0;
  loop_max_us_ = 0;
  long_ticks_ = 0;
}

void Scheduler::tick() {
  const std::uint64_t now = clock_->now_us();
  const std::uint64_t sw_start = clock_->stopwatch_us();
  for (std::size_t i = 0; i < table_.size(); ++i) {
    const TaskSpec& t = table_[i];
    TaskStats& s = stats_[i];
    if (now < s.next_due_us) continue;
    const std::uint64_t used = clock_->stopwatch_us() - sw_start;
    if (used + t.budget_us > tick_us_) continue;  // does not fit: waits for the next tick
    const std::uint64_t t0 = clock_->stopwatch_us();
    t.run(task_ctx_);
    const std::uint32_t took = static_cast<std::uint32_t>(clock_->stopwatch_us() - t0);
    ++s.runs;
    s.total_us += took;
    s.last_us = took;
    if (took > s.max_us) s.max_us = took;
    if (took > t.budget_us) {
      ++s.overruns;
      if (on_overrun_) on_overrun_(overrun_ctx_, OverrunReport{t.name, took, t.budget_us});
    }
    if (now >= s.next_due_us + tick_us_) ++s.slips;
    const std::uint64_t period = 1000000u / t.rate_hz;
    s.next_due_us += period;
    if (s.next_due_us <= now) s.next_due_us = now + period;  // far behind: resynchronise
  }
  if (job_ != nullptr) {
    const std::uint64_t used = clock_->stopwatch_us() - sw_start;
    const std::uint64_t left = used < tick_us_ ? tick_us_ - used : 0;
    const std::uint32_t slice = static_cast<std::uint32_t>(left < job_slice_us_ ? left : job_slice_us_);
    if (slice > 0) {
      const std::uint64_t j0 = clock_->stopwatch_us();
      if (job_->step(slice, *clock_)) job_ = nullptr;
      job_us_ += clock_->stopwatch_us() - j0;
    }
  }
  const std::uint32_t loop_us = static_cast<std::uint32_t>(clock_->stopwatch_us() - sw_start);
  if (loop_us > loop_max_us_) loop_max_us_ = loop_us;
  long_ticks_ += loop_us > tick_us_;
  ++ticks_;
  next_tick_us_ += tick_us_;
  if (next_tick_us_ < now) next_tick_us_ = now + tick_us_;
  clock_->sleep_until_us(next_tick_us_);
}

}  // namespace magpie::fw
