#include <catch2/catch.hpp>

#include <cstring>
#include <string>
#include <vector>

#include "firmware/scheduler.hpp"

using namespace magpie;
using namespace magpie::fw;

namespace {

// A clock whose stopwatch advances only when a task "burns" time: fully deterministic.
class ScriptedClock : public hal::Clock {
 public:
  std::uint64_t now_us() const override { return now_; }
  void sleep_until_us(std::uint64_t t) override {
    if (t > now_) now_ = t;
  }
  std::uint64_t stopwatch_us() const override { return sw_; }
  void burn(std::uint64_t us) { sw_ += us; }

 private:
  std::uint64_t now_ = 0, sw_ = 0;
};

struct Ctx {
  ScriptedClock* clock;
  int fast_runs = 0, slow_runs = 0, low_runs = 0;
  std::uint64_t slow_burn = 10;
};

void fast(void* c) { ++static_cast<Ctx*>(c)->fast_runs; static_cast<Ctx*>(c)->clock->burn(5); }
void slow(void* c) {
  auto* x = static_cast<Ctx*>(c);
  ++x->slow_runs;
  x->clock->burn(x->slow_burn);
}
void low(void* c) { ++static_cast<Ctx*>(c)->low_runs; static_cast<Ctx*>(c)->clock->burn(100); }

}  // namespace

TEST_CASE("task table validation names the offending task") {
  const TaskSpec bad_rate[] = {{"servo", 150, 100, 0, &fast}};
  auto s = validate_task_table(bad_rate, 200);
  REQUIRE_FALSE(s.ok());
  CHECK(s.code() == Err::config);
  CHECK(std::strstr(s.message(), "servo") != nullptr);

  const TaskSpec over_budget[] = {{"console", 100, 6000, 0, &fast}};
  REQUIRE_FALSE(validate_task_table(over_budget, 200).ok());

  const TaskSpec dup[] = {{"a", 100, 10, 0, &fast}, {"a", 100, 10, 1, &fast}};
  CHECK(std::strstr(validate_task_table(dup, 200).message(), "repeated") != nullptr);

  const TaskSpec order[] = {{"a", 100, 10, 2, &fast}, {"b", 100, 10, 1, &fast}};
  CHECK(std::strstr(validate_task_table(order, 200).message(), "priority") != nullptr);

  const TaskSpec good[] = {{"a", 200, 10, 0, &fast}, {"b", 50, 10, 1, &fast}};
  CHECK(validate_task_table(good, 200).ok());
}

TEST_CASE("tasks run at their rates and overruns are reported with name and times") {
  ScriptedClock clock;
  Ctx ctx{&clock};
  ctx.slow_burn = 250;  // over its 200 us budget
  const TaskSpec table[] = {{"fast", 200, 20, 0, &fast}, {"slow", 50, 200, 1, &slow}};
  Scheduler s;
  REQUIRE(s.init(table, 200, 1000, clock, &ctx).ok());
  std::vector<std::string> reports;
  s.set_overrun_handler(
      [](void* c, const OverrunReport& r) {
        static_cast<std::vector<std::string>*>(c)->push_back(std::string(r.task) + " " + std::to_string(r.measured_us) +
                                                             "/" + std::to_string(r.allowed_us));
      },
      &reports);
  for (int i = 0; i < 200; ++i) s.tick();  // one second of board time
  CHECK(ctx.fast_runs == 200);
  CHECK(ctx.slow_runs == 50);
  CHECK(s.stats(1).overruns == 50);
  CHECK(s.stats(1).max_us == 250);
  CHECK(s.stats(0).overruns == 0);
  REQUIRE(!reports.empty());
  CHECK(reports.front() == "slow 250/200");
  CHECK(clock.now_us() == 1000000);
}

TEST_CASE("a task whose budget does not fit what is left waits for the next tick and counts a slip") {
  ScriptedClock clock;
  Ctx ctx{&clock};
  ctx.slow_burn = 4500;  // overruns its 4 ms budget and eats most of the 5 ms tick
  const TaskSpec table[] = {{"hog", 200, 4000, 0, &slow}, {"low", 100, 900, 1, &low}};
  Scheduler s;
  REQUIRE(s.init(table, 200, 0, clock, &ctx).ok());
  for (int i = 0; i < 10; ++i) s.tick();
  CHECK(ctx.slow_runs == 10);
  CHECK(ctx.low_runs == 0);  // 4500 used + 900 > 5000: never fits
  ctx.slow_burn = 1000;
  for (int i = 0; i < 4; ++i) s.tick();
  CHECK(ctx.low_runs >= 1);
  CHECK(s.stats(1).slips >= 1);  // it ran more than a tick after it was due
}

namespace {
class CountingJob : public BackgroundJob {
 public:
  const char* name() const override { return "count"; }
  bool step(std::uint32_t budget_us, const hal::Clock&) override {
    budgets.push_back(budget_us);
    return ++steps == 3;
  }
  int steps = 0;
  std::vector<std::uint32_t> budgets;
};
}  // namespace

TEST_CASE("the background job gets the rest of the tick, capped by the slice, until it finishes") {
  ScriptedClock clock;
  Ctx ctx{&clock};
  const TaskSpec table[] = {{"fast", 200, 20, 0, &fast}};
  Scheduler s;
  REQUIRE(s.init(table, 200, 3000, clock, &ctx).ok());
  CountingJob job;
  s.set_job(&job);
  for (int i = 0; i < 6; ++i) s.tick();
  CHECK(job.steps == 3);
  CHECK(s.job() == nullptr);
  REQUIRE(job.budgets.size() == 3);
  CHECK(job.budgets[0] == 3000);
}

namespace {
// A job that burns its slice plus `over_us` on its second step only.
class OverrunningJob : public BackgroundJob {
 public:
  explicit OverrunningJob(ScriptedClock& c) : clock_(c) {}
  const char* name() const override { return "overrun"; }
  bool step(std::uint32_t budget_us, const hal::Clock&) override {
    clock_.burn(budget_us + (++steps == 2 ? over_us : 0));
    return steps == 4;
  }
  ScriptedClock& clock_;
  std::uint64_t over_us = 2500;
  int steps = 0;
};
}  // namespace

TEST_CASE("a tick that a job's overrun makes longer than the tick is counted, and only that one") {
  ScriptedClock clock;
  Ctx ctx{&clock};
  const TaskSpec table[] = {{"fast", 200, 20, 0, &fast}};
  Scheduler s;
  REQUIRE(s.init(table, 200, 3000, clock, &ctx).ok());
  OverrunningJob job(clock);
  s.set_job(&job);
  for (int i = 0; i < 6; ++i) s.tick();
  CHECK(job.steps == 4);
  // 5 us of task + 3000 us of slice fit the 5000 us tick; with 2500 us more they do not.
  CHECK(s.long_ticks() == 1);
  CHECK(s.loop_max_us() == 5 + 3000 + 2500);
  CHECK(s.stats(0).overruns == 0);  // the task itself kept its budget
  s.reset_stats();
  CHECK(s.long_ticks() == 0);
}
