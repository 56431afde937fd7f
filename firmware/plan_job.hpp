// Grasp planning as the firmware's background job, driven from the console:
//   plan start FILE.ply [deadline_ms]   load oriented points from storage, plan in the background
//   plan status                         state, voxels, candidates, verified, best F, cut, arena
//   plan export FILE.json               the ranked grasps, the same JSON as `magpie plan`
// `plan start` reads and checks the PLY at once (a missing or corrupt file, or a busy job
// slot, is an error reply and leaves the previous plan as it was); only then is the board's
// "planning" arena reset and the points copied into it. The job's first slice builds the
// voxel model and hierarchy (grasp::PlanJob::start, a few ms for a 5 mm model); the search
// then runs in slices of the scheduler's job budget. With a deadline (board time from
// `plan start`) the planner stops at it and keeps the best grasp so far, marked cut.
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "algo/grasp/plan_job.hpp"
#include "firmware/command.hpp"
#include "firmware/memory.hpp"
#include "firmware/scheduler.hpp"
#include "hal/board.hpp"

namespace magpie::fw {

class PlanningJob final : public BackgroundJob {
 public:
  enum class State { idle, loaded, running, done, failed };

  PlanningJob(hal::Board& board, MemoryMap& memory) : board_(board), memory_(memory) {}

  // Reads FILE from the board's storage and checks it (points with normals); on success the
  // planning arena holds the points and the job is ready for the scheduler. deadline_ms = 0:
  // no deadline. On error nothing changes.
  Status load(const char* file, double deadline_ms);

  const char* name() const override { return "plan"; }
  bool step(std::uint32_t budget_us, const hal::Clock& clock) override;

  State state() const { return state_; }
  const char* state_name() const;
  const Error& error() const { return error_; }
  const grasp::PlanJob* plan() const { return plan_ ? &*plan_ : nullptr; }
  double time_ms() const { return cpu_us_ / 1000.0; }  // planning CPU time summed over slices
  const char* file() const { return file_; }
  std::size_t points() const { return points_.size(); }
  std::size_t arena_high_water() const { return arena_ ? arena_->high_water() : 0; }
  std::size_t arena_capacity() const { return arena_ ? arena_->capacity() : 0; }
  // The grasps in the JSON (only when done).
  Result<std::string> json() const;

 private:
  StepState begin();  // first slice: models and planner start

  hal::Board& board_;
  MemoryMap& memory_;
  Arena* arena_ = nullptr;
  std::span<pc::OrientedPoint> points_;
  grasp::PlanRequest req_;
  std::optional<grasp::PlanJob> plan_;
  State state_ = State::idle;
  Error error_;
  char file_[96] = {};
  double deadline_ms_ = 0;
  std::uint64_t deadline_at_us_ = 0;  // board time
  std::uint64_t cpu_us_ = 0;
  double manip_ref_ = 0;  // the arm's F3 scale, computed at the first plan
};

// `plan start|status|export`; the group's context is the Firmware.
std::span<const Command> plan_commands();

}  // namespace magpie::fw
