#include "firmware/plan_job.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "algo/grasp/grasp_json.hpp"
#include "algo/pointcloud/ply_io.hpp"
#include "firmware/firmware.hpp"

namespace magpie::fw {

Status PlanningJob::load(const char* file, double deadline_ms) {
  if (!(deadline_ms >= 0)) return Error::make(Err::out_of_range, "plan: deadline_ms must be >= 0");
  if (state_ == State::loaded || state_ == State::running) return Error::make(Err::busy, "plan: a plan is running");
  // Everything that can fail on the input is checked before the arena is touched, so a bad
  // file leaves the previous plan (and its export) intact. Loading allocates outside the
  // arenas, as `model export` does for its encoding; the planning itself does not.
  auto bytes = board_.storage().read(file);
  if (!bytes) return bytes.error();
  auto cloud = pc::parse_ply(std::span<const char>(bytes->data(), bytes->size()), file);
  if (!cloud) return cloud.error();
  if (cloud->points.empty()) return Error::make(Err::bad_argument, "plan: %s holds no points", file);
  if (!cloud->has_normals) return Error::make(Err::bad_argument, "plan: %s: points have no normals (nx ny nz)", file);
  auto arena = memory_.arena("planning");
  if (!arena) return arena.error();
  Arena& a = **arena;
  if (cloud->points.size() * sizeof(pc::OrientedPoint) > a.capacity())
    return Error::make(Err::pool_exhausted, "arena 'planning' exhausted: %zu points do not fit", cloud->points.size());

  plan_.reset();
  a.reset();
  auto pts = a.alloc_array<pc::OrientedPoint>(cloud->points.size());
  if (!pts) return pts.error();
  std::copy(cloud->points.begin(), cloud->points.end(), pts->begin());
  arena_ = &a;
  points_ = *pts;

  const hal::BoardDesc& d = board_.desc();
  req_ = grasp::PlanRequest{};
  req_.voxel.voxel = d.voxel_size;
  req_.planner.approach_margin = d.approach_margin;
  // As `magpie plan` without --table-z: the desk is where the model stops.
  float lo = points_[0].z;
  for (const auto& p : points_) lo = std::min(lo, p.z);
  req_.voxel.table_z = lo;
  std::snprintf(file_, sizeof file_, "%s", file);
  deadline_ms_ = deadline_ms;
  deadline_at_us_ = board_.clock().now_us() + static_cast<std::uint64_t>(deadline_ms * 1000);
  cpu_us_ = 0;
  error_ = Error{};
  state_ = State::loaded;
  return {};
}

StepState PlanningJob::begin() {
  // The F3 scale is a property of the arm: computed once (a few ms), kept for later plans.
  if (manip_ref_ == 0) manip_ref_ = grasp::reference_manipulability(board_.desc().arm);
  req_.planner.manip_ref = manip_ref_;
  const hal::BoardDesc& d = board_.desc();
  plan_.emplace();
  if (Status s = plan_->start(points_, req_, {&d.arm, &d.gripper, &d.base}, *arena_); !s) {
    error_ = s.error();
    return StepState::failed;
  }
  return StepState::running;
}

bool PlanningJob::step(std::uint32_t budget_us, const hal::Clock& clock) {
  const std::uint64_t t0 = clock.stopwatch_us();
  StepState s = StepState::running;
  if (state_ == State::loaded) {
    s = begin();
    state_ = s == StepState::failed ? State::failed : State::running;
  } else if (state_ == State::running) {
    if (deadline_ms_ > 0 && clock.now_us() >= deadline_at_us_) {
      plan_->planner().mark_cut();  // anytime: the best grasp so far stands
      s = StepState::done;
    } else {
      const auto now = [](const void* c) { return static_cast<const hal::Clock*>(c)->stopwatch_us(); };
      s = plan_->step(Budget{now, &clock, t0 + budget_us});
    }
    if (s != StepState::running) state_ = s == StepState::done ? State::done : State::failed;
  } else {
    s = StepState::done;  // nothing to do (the scheduler should not hold an idle job)
  }
  cpu_us_ += clock.stopwatch_us() - t0;
  return state_ != State::loaded && state_ != State::running;
}

const char* PlanningJob::state_name() const {
  switch (state_) {
    case State::idle: return "idle";
    case State::loaded: return "loading";
    case State::running: return "running";
    case State::done: return "done";
    case State::failed: return "failed";
  }
  return "?";
}

Result<std::string> PlanningJob::json() const {
  if (state_ != State::done || !plan_) return Error::make(Err::busy, "plan: no finished plan to export (state %s)", state_name());
  return grasp::grasps_to_json(*plan_, board_.desc().gripper, time_ms());
}

// ---- console --------------------------------------------------------------------------------
namespace {

Status cmd_plan_start(Firmware& fw, const Args& a, Reply& out) {
  char name[96];
  MAGPIE_TRY(copy_token(a[1], name, sizeof name, "file name"));
  double deadline_ms = 0;
  if (a.has(2)) {
    auto d = parse_double(a[2], "deadline_ms");
    if (!d) return d.error();
    if (!(*d > 0)) return Error::make(Err::out_of_range, "plan: deadline_ms must be > 0");
    deadline_ms = *d;
  }
  // The job slot and the planning arena are shared with the mission: refuse while either is taken.
  if (fw.job_running()) return Error::make(Err::busy, "plan: the job slot is busy");
  if (fw.mission().active()) return Error::make(Err::busy, "plan: a mission is running (it owns the planning arena)");
  PlanningJob& job = fw.planning();
  MAGPIE_TRY(job.load(name, deadline_ms));
  MAGPIE_TRY(fw.start_job(&job));
  out.summary("plan started %s points=%zu deadline_ms=%.0f", name, job.points(), deadline_ms);
  return {};
}

Status cmd_plan_status(Firmware& fw, Reply& out) {
  const PlanningJob& job = fw.planning();
  const grasp::PlanJob* p = job.plan();
  if (!p) {
    out.summary("plan state=%s file=%s", job.state_name(), job.file()[0] ? job.file() : "-");
    if (job.state() == PlanningJob::State::failed) out.line("error:%d %s", static_cast<int>(job.error().code), job.error().text);
    return {};
  }
  const grasp::PlanStats& s = p->planner().stats();
  const auto gs = p->planner().grasps();
  out.summary("plan state=%s file=%s voxels=%zu/%d/%d candidates=%d verified=%d grasps=%zu best_F=%.4f cut=%d time_ms=%.1f "
              "arena_hw=%zu arena_cap=%zu",
              job.state_name(), job.file(), p->model().voxels.size(), p->hierarchy().kept_b, p->hierarchy().kept_c,
              s.candidates, s.verified, gs.size(), gs.empty() ? 0.0 : gs[0].F, s.cut ? 1 : 0, job.time_ms(),
              job.arena_high_water(), job.arena_capacity());
  if (job.state() == PlanningJob::State::done && gs.empty()) out.line("reason %s", p->planner().reason());
  if (job.state() == PlanningJob::State::failed) out.line("error:%d %s", static_cast<int>(job.error().code), job.error().text);
  return {};
}

Status cmd_plan_export(Firmware& fw, const Args& a, Reply& out) {
  char name[96];
  MAGPIE_TRY(copy_token(a[1], name, sizeof name, "file name"));
  // A job-context command like `model export`: the JSON text is built outside the arenas.
  auto text = fw.planning().json();
  if (!text) return text.error();
  MAGPIE_TRY(fw.board().storage().write_atomic(name, text->data(), text->size()));
  out.summary("plan exported %zu grasps to %s (%zu bytes)", fw.planning().plan()->planner().grasps().size(), name,
              text->size());
  return {};
}

Status cmd_plan(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = *static_cast<Firmware*>(ctx);
  if ((a.n == 2 || a.n == 3) && a[0] == "start") return cmd_plan_start(fw, a, out);
  if (a.n == 1 && a[0] == "status") return cmd_plan_status(fw, out);
  if (a.n == 2 && a[0] == "export") return cmd_plan_export(fw, a, out);
  return Error::make(Err::bad_argument, "usage: plan start FILE.ply [deadline_ms] | plan status | plan export FILE.json");
}

constexpr Command kPlanCommands[] = {
    {"plan", "plan start FILE.ply [deadline_ms] | plan status | plan export FILE.json",
     "grasp planning job on a stored oriented-point PLY: state, voxels, candidates, best F, cut; export grasps JSON",
     &cmd_plan},
};

}  // namespace

std::span<const Command> plan_commands() { return kPlanCommands; }

}  // namespace magpie::fw
