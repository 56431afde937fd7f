// The modeling job's slice guard (ModelConfig::slice_guard): a slice does not begin a unit that
// the time it has left cannot hold, judged by what units of that kind cost lately. Run on the
// emulator's rendered views of the built-in box with a clock of the test's own, on which every
// reading costs the same: a tracking or matching unit then always costs one reading, so with the
// guard no slice of the capture may end past its deadline, and without it many do. The guard
// only moves where slices end: the model must be the same point for point.
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "tools/bench/rendered_model.hpp"

using namespace magpie;

namespace {

// A clock that every reading advances by `step_us` (a unit of tracking reads it once, at its end).
struct SteppingClock {
  mutable std::uint64_t t = 0;
  std::uint64_t step_us = 700;
  static std::uint64_t now(const void* ctx) {
    const auto* c = static_cast<const SteppingClock*>(ctx);
    return c->t += c->step_us;
  }
};

void guard_off(model::ModelConfig& c) { c.slice_guard = false; }

rendered::RunResult run(bool guard, double slice_ms = 3) {
  cv::setNumThreads(1);
  cv::setRNGSeed(1);
  auto scene = rendered::load_scene("builtin:box", 1);
  REQUIRE(scene.ok());
  SteppingClock clock;
  rendered::RunSpec spec;
  spec.capture.views = 24;
  spec.slice_ms = slice_ms;
  spec.clock = &SteppingClock::now;
  spec.clock_ctx = &clock;
  // The slice's end is read once more after step() returns: one reading of slack.
  spec.late_slack_us = clock.step_us;
  if (!guard) spec.tune = &guard_off;
  return rendered::run_capture(**scene, spec);
}

}  // namespace

TEST_CASE("modeling job: the slice guard keeps the capture's slices inside their deadline, same model",
          "[model][rendered]") {
  const rendered::RunResult on = run(true), off = run(false);
  INFO((on.status ? "modelled" : on.status.error().text));
  REQUIRE(on.status.ok());
  REQUIRE(off.status.ok());
  WARN("slices late during the capture: guard " << on.late_capture_slices << " of " << on.slices << " (" << on.deferred_units
                                                << " units deferred), no guard " << off.late_capture_slices << " of "
                                                << off.slices);
  CHECK(off.late_capture_slices > 10);
  CHECK(on.late_capture_slices == 0);
  CHECK(on.deferred_units > 0);
  CHECK(off.deferred_units == 0);
  // Where slices end changes nothing else.
  REQUIRE(on.model.size() == off.model.size());
  REQUIRE(on.model.size() > 2000);
  long differ = 0;
  for (std::size_t i = 0; i < on.model.size(); ++i)
    differ += on.model[i].x != off.model[i].x || on.model[i].y != off.model[i].y || on.model[i].z != off.model[i].z ||
              on.model[i].nx != off.model[i].nx;
  CHECK(differ == 0);
}

TEST_CASE("modeling job: with the slice guard, a budget that does not run out still runs to the end in one step",
          "[model][rendered]") {
  // One step() per frame while they come (it returns when it waits for the next one), one more
  // for the rest: the guard may only end a slice that its deadline would end.
  const rendered::RunResult r = run(true, 1e9);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE(r.status.ok());
  CHECK(r.slices == 24 + 1);
  CHECK(r.deferred_units == 0);
  CHECK(r.model.size() > 2000);
}
