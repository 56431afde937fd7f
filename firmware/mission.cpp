#include "firmware/mission.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

#include "algo/nav/potential_field.hpp"
#include "firmware/firmware.hpp"

namespace magpie::fw {

const char* mission_state_name(MissionState s) {
  switch (s) {
    case MissionState::idle: return "idle";
    case MissionState::prepare: return "prepare";
    case MissionState::drive_standoff: return "drive_standoff";
    case MissionState::capture: return "capture";
    case MissionState::model: return "model";
    case MissionState::plan: return "plan";
    case MissionState::stow: return "stow";
    case MissionState::drive_grasp: return "drive_grasp";
    case MissionState::pregrasp: return "pregrasp";
    case MissionState::approach: return "approach";
    case MissionState::close: return "close";
    case MissionState::weigh: return "weigh";
    case MissionState::replan: return "replan";
    case MissionState::set_down: return "set_down";
    case MissionState::lift: return "lift";
    case MissionState::verify: return "verify";
    case MissionState::carry: return "carry";
    case MissionState::handover: return "handover";
    case MissionState::store: return "store";
    case MissionState::done: return "done";
    case MissionState::failed: return "failed";
    case MissionState::aborted: return "aborted";
  }
  return "?";
}

namespace {

// Per-state time limits [s of board time]. Modeling and planning are CPU-bound background
// work: their limits are generous because simulated time only advances one tick per slice.
double timeout_of(MissionState s) {
  switch (s) {
    case MissionState::prepare: return 10;
    case MissionState::drive_standoff: return 90;
    case MissionState::capture: return 240;
    case MissionState::model: return 900;
    case MissionState::plan: return 300;
    case MissionState::stow: return 20;
    case MissionState::drive_grasp: return 60;
    case MissionState::pregrasp: return 30;
    case MissionState::approach: return 30;
    case MissionState::close: return 6;
    case MissionState::weigh: return 10;
    case MissionState::replan: return 300;
    case MissionState::set_down: return 30;
    case MissionState::lift: return 15;
    case MissionState::verify: return 2;
    case MissionState::carry: return 150;
    case MissionState::handover: return 40;
    case MissionState::store: return 30;
    default: return 1e9;
  }
}

constexpr double kArmTolerance = 0.01;    // [rad] per joint: arrived
constexpr double kSettleS = 0.3;          // camera still before a frame
// [N] per finger, once the object is weighed within what the model said (more in proportion
// above it). Until then it is squeezed at the gripper's full force: the force the planner's hold
// tests rate a grasp at (PlannerParams::grip_force 0), for an object whose mass is the model's guess.
constexpr double kGripForce = 30;
constexpr double kMinHeldWidth = 0.002;   // [m] jaws not closed on nothing
constexpr double kHandoverDistance = 0.85;  // base centre to the person [m]
constexpr double kHoldForPersonS = 1.0;   // the person takes hold before the jaws open
constexpr int kFrameRetries = 3;
constexpr double kFarDriveLimitS = 60;      // to the far standoff, before the far leg is dropped
constexpr double kWaypointReachedM = 0.08;  // a route waypoint counts as passed this close
// Weighing the held object: the arm still with the object on the desk, then lifted by the
// first kWeighLiftSteps postures of the lift path (10 cm in kPathSteps: 3.3 cm) and still again;
// the torques of each posture averaged from kWeighAverageFromS to kWeighSettleS after it is
// reached (20 readings at 50 Hz: the 0.05 N m sensor noise down to 0.011).
constexpr double kWeighSettleS = 0.5;
constexpr double kWeighAverageFromS = 0.1;
constexpr int kWeighLiftSteps = 2;
// Weighed more than the grasp was planned to hold (Grasp::hold_mass) by this share: planned
// again for the weighed mass (the estimate's error on the YCB objects is under 2 %).
constexpr double kWeighMargin = 0.10;
// The re-planned best grasp is the one in the hand (the planner's own near-duplicate test).
constexpr double kSameGraspM = 0.01;
constexpr double kSameGraspDeg = 20;

}  // namespace

Mission::Mission(Firmware& fw) : fw_(fw), work_(fw.board(), fw.memory(), fw.modeling()) {}

std::uint64_t Mission::now() const { return fw_.board().clock().now_us(); }
double Mission::in_state_s() const { return static_cast<double>(now() - state_start_us_) * 1e-6; }

void Mission::enter(MissionState s) {
  const std::uint64_t t = now();
  state_us_[static_cast<int>(state_)] += t - state_start_us_;
  state_ = s;
  state_start_us_ = t;
  entered_ = false;
  step_ = 0;
  path_step_ = 0;
  route_step_ = 0;
  if (!finished()) fw_.emit("mission %s t=%.3f", mission_state_name(s), static_cast<double>(t) * 1e-6);
}

void Mission::fail(Err code, const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  error_ = Error::vmake(code, fmt, ap);
  va_end(ap);
  const MissionState where = state_;
  (void)fw_.command_base(0, 0, 0.1);
  fw_.board().arm().stop();
  if (fw_.scheduler().job() == &work_) fw_.scheduler().set_job(nullptr);
  enter(MissionState::failed);
  fw_.emit("mission failed in=%s error:%d %s", mission_state_name(where), static_cast<int>(code), error_.text);
}

bool Mission::timed_out(double seconds, const char* what) {
  if (in_state_s() <= seconds) return false;
  fail(Err::timeout, "%s: %s not done within %.0f s", mission_state_name(state_), what, seconds);
  return true;
}

Status Mission::start(const Vec3& object) {
  if (active()) return Error::make(Err::busy, "mission already running (state %s)", mission_state_name(state_));
  if (fw_.estopped()) return Error::make(Err::estopped, "emergency stop active (send ~ or resume)");
  if (fw_.job_running()) return Error::make(Err::busy, "job '%s' is still running", fw_.scheduler().job()->name());
  if (!object.allFinite()) return Error::make(Err::bad_argument, "object position not finite");
  object_ = object;
  work_.set_object(object);
  work_.begin_mission();
  error_ = Error{};
  weigh_ = Weighing{};
  replanned_ = false;
  give_up_ = Error{};
  arm_weight_.reset();
  for (auto& t : state_us_) t = 0;
  started_us_ = now();
  state_ = MissionState::idle;
  state_start_us_ = started_us_;
  paused_ = false;
  fw_.emit("mission start object=%.3f,%.3f,%.3f", object.x(), object.y(), object.z());
  enter(MissionState::prepare);
  return {};
}

void Mission::abort(const char* why) {
  if (!active()) return;
  (void)fw_.command_base(0, 0, 0.1);
  fw_.board().arm().stop();
  if (fw_.scheduler().job() == &work_) fw_.scheduler().set_job(nullptr);
  error_ = Error::make(Err::ok, "aborted (%s)", why);
  const MissionState where = state_;
  enter(MissionState::aborted);
  fw_.emit("mission aborted in=%s (%s)", mission_state_name(where), why);
}

// ---- helpers --------------------------------------------------------------------------------
bool Mission::command_arm(const JointVector& q, const char* what) {
  if (Status s = fw_.board().arm().set_target(q); !s) {
    fail(s.code(), "%s: arm refused %s target: %s", mission_state_name(state_), what, s.message());
    return false;
  }
  arm_goal_ = q;
  return true;
}

bool Mission::follow(const JointPath& path, const char* what) {
  // path_step_ counts the postures reached; entering a state resets it (enter()).
  if (path_step_ >= path.count) return true;
  const JointVector& q = path.q[static_cast<std::size_t>(path_step_)];
  if (arm_goal_ != q && !command_arm(q, what)) return false;
  if (!arm_at(q)) return false;
  ++path_step_;
  return path_step_ >= path.count;
}

bool Mission::arm_at(const JointVector& q) {
  const hal::ArmState a = fw_.board().arm().state();
  if (a.moving) return false;
  for (int i = 0; i < kArmJoints; ++i)
    if (!(std::abs(a.q[i] - q[i]) <= kArmTolerance)) return false;  // a goal not sent (NaN) is not reached
  return true;
}

bool Mission::holding() const {
  const hal::GripperState g = fw_.board().gripper().state();
  return g.contact[0] && g.contact[1] && g.width > kMinHeldWidth;
}

bool Mission::drive_to(const Pose2& goal, double final_clearance, bool pass_through) {
  const hal::Odometry o = fw_.board().wheels().odometry();
  if (o.bumper) {
    fail(Err::hardware, "%s: base bumped into something at %.3f,%.3f", mission_state_name(state_), o.pose.x, o.pose.y);
    return false;
  }
  // A waypoint on the way is passed, not stopped at: the next one's command follows at once.
  if (pass_through && std::hypot(goal.x - o.pose.x, goal.y - o.pose.y) < kWaypointReachedM) return true;
  nav::FieldParams p;
  p.robot_radius = fw_.board().desc().base.radius;
  // A goal close to an obstacle (the desk) must not be pushed away by that obstacle.
  p.influence = std::clamp(final_clearance - 0.01, 0.03, 0.45);
  p.goal_tolerance = 0.02;
  p.yaw_tolerance = 0.02;
  const nav::DriveCommand c = nav::potential_field_step(work_.site().map, p, o.pose, goal);
  if (c.arrived) {
    (void)fw_.command_base(0, 0, 0.1);  // odometry keeps its last speed once the wheels stop
    return true;
  }
  if (Status s = fw_.command_base(c.v, c.w, 0.3); !s) {
    fail(s.code(), "%s: base refused (%.3f, %.3f): %s", mission_state_name(state_), c.v, c.w, s.message());
    return false;
  }
  return false;
}

bool Mission::drive_route(const nav::Route& route, bool reverse, const Pose2& goal, double final_clearance) {
  // Forward: the route's waypoints, its last being `goal`; reverse: back along them to `goal`.
  const int n = route.count;  // waypoints, the last being the far standoff
  if (reverse && route_step_ == 0) {
    // Back from wherever the base stopped along the route: from its nearest waypoint on.
    const hal::Odometry o = fw_.board().wheels().odometry();
    double best = 1e9;
    for (int i = 0; i + 1 < n; ++i) {
      const double d = (route.points[static_cast<std::size_t>(i)] - Vec2(o.pose.x, o.pose.y)).norm();
      if (d < best) best = d, route_step_ = n - 2 - i;
    }
  }
  while (route_step_ < n - 1) {
    const int i = reverse ? n - 2 - route_step_ : route_step_;
    const Vec2 w = route.points[static_cast<std::size_t>(i)];
    const hal::Odometry o = fw_.board().wheels().odometry();
    const Pose2 via{w.x(), w.y(), std::atan2(w.y() - o.pose.y, w.x() - o.pose.x)};
    if (!drive_to(via, nav::FieldParams{}.influence + 0.01, true)) return false;
    ++route_step_;
  }
  return drive_to(goal, final_clearance);
}

// Starts `k` once per state (step_ 0 -> 1); true once it finished well.
bool Mission::job_finished(const char* what) {
  if (!work_.done()) return false;
  if (!work_.result().ok()) {
    fail(work_.result().code(), "%s", work_.result().message());
    return false;
  }
  if (work_.detail()[0]) fw_.emit("mission %s %s", what, work_.detail());
  return true;
}

// ---- the task -------------------------------------------------------------------------------
void Mission::tick() {
  if (!active()) return;
  // A lost object first: a falling object may then touch the arm, and the drop is the cause.
  const bool carrying = state_ == MissionState::weigh || state_ == MissionState::replan ||
                        state_ == MissionState::lift || state_ == MissionState::verify ||
                        state_ == MissionState::carry || (state_ == MissionState::handover && step_ < 3) ||
                        (state_ == MissionState::set_down && step_ <= 1);
  if (carrying && !holding()) {
    const hal::GripperState g = fw_.board().gripper().state();
    if (state_ == MissionState::weigh && work_.motion().grasp.hold_mass > 0) {
      // Lost as it left the desk, before it could be weighed: heavier than the grasp was planned
      // to hold, or held further from its centre of mass than the model put it.
      fw_.emit("mission weigh lost the object as it left the desk: it weighs more than the %.3f kg the grasp was "
               "planned to hold (model %.3f kg), or its weight sits further off than the model's",
               work_.motion().grasp.hold_mass, work_.planned_mass());
      fail(Err::hardware, "weigh: object dropped as it left the desk (over the %.2f kg planned): contact %d,%d",
           work_.motion().grasp.hold_mass, g.contact[0] ? 1 : 0, g.contact[1] ? 1 : 0);
      return;
    }
    fail(Err::hardware, "%s: object dropped (slipped out of the hand): contact %d,%d width %.1f mm",
         mission_state_name(state_), g.contact[0] ? 1 : 0, g.contact[1] ? 1 : 0, g.width * 1000);
    return;
  }
  const hal::ArmState a = fw_.board().arm().state();
  if (a.collision) {
    fail(Err::hardware, "%s: arm collision", mission_state_name(state_));
    return;
  }
  if (a.fault) {
    fail(Err::hardware, "%s: arm drive fault", mission_state_name(state_));
    return;
  }
  if (fw_.estopped()) {
    if (!paused_) {
      paused_ = true;
      paused_at_us_ = now();
      fw_.emit("mission paused in=%s (estop; ~ resumes)", mission_state_name(state_));
    }
    return;
  }
  if (paused_) {
    // The pause does not count against the state's timeout; motion is commanded again.
    const std::uint64_t p = now() - paused_at_us_;
    state_start_us_ += p;
    mark_us_ += p;
    paused_ = false;
    entered_ = false;
    // The stop dropped the arm's target: a path being followed (lift, set-down, carry) sends its
    // posture again (follow() sends only a goal it has not sent).
    arm_goal_.fill(std::numeric_limits<double>::quiet_NaN());
    fw_.emit("mission resumed in=%s", mission_state_name(state_));
  }
  if (timed_out(timeout_of(state_), mission_state_name(state_))) return;
  step_state();
}

void Mission::step_state() {
  hal::Board& b = fw_.board();
  auto start_work = [&](MissionWork::Kind k) {
    if (step_ != 0) return true;
    if (fw_.job_running()) return false;  // another job holds the slot: wait (the timeout applies)
    work_.request(k);
    if (!fw_.start_job(&work_).ok()) return false;
    step_ = 1;
    return true;
  };
  switch (state_) {
    case MissionState::prepare:
      if (!start_work(MissionWork::Kind::prepare)) return;
      if (job_finished("prepare")) enter(MissionState::drive_standoff);
      return;
    case MissionState::drive_standoff: {
      if (!entered_) {
        // Arm folded while the base moves.
        if (!command_arm(b.desc().arm_home, "home")) return;
        entered_ = true;
      }
      const Pose2& goal = work_.standoff(work_.leg());
      if (work_.leg() > 0 && in_state_s() > kFarDriveLimitS) {
        // The far side only completes the model: without it the near leg still makes one.
        fw_.emit("mission capture far leg skipped: standoff not reached within %.0f s", kFarDriveLimitS);
        work_.drop_current_leg();
        enter(MissionState::model);
        return;
      }
      const double clearance = work_.site().map.clearance(Vec2(goal.x, goal.y)) - b.desc().base.radius;
      const bool there = work_.leg() == 0 ? drive_to(goal, clearance) : drive_route(work_.far_route(), false, goal, clearance);
      if (there && arm_at(b.desc().arm_home)) enter(MissionState::capture);
      return;
    }
    case MissionState::capture:
      step_capture();
      return;
    case MissionState::model:
      if (!start_work(MissionWork::Kind::model)) return;
      if (job_finished("model")) enter(MissionState::plan);
      return;
    case MissionState::plan:
      if (!start_work(work_.reused() ? MissionWork::Kind::load_library : MissionWork::Kind::plan)) return;
      if (job_finished(work_.reused() ? "library" : "plan")) enter(MissionState::stow);
      return;
    case MissionState::stow:
      if (!entered_) {
        if (!command_arm(b.desc().arm_home, "home")) return;
        entered_ = true;
      }
      if (arm_at(b.desc().arm_home)) enter(MissionState::drive_grasp);
      return;
    case MissionState::drive_grasp: {
      const Pose2 goal = work_.grasps()[0].base;
      if (step_ == 0 && work_.at_far_side()) {
        // Back round the desk to the near standoff first, the way the base came.
        const Pose2& near = work_.standoff(0);
        const double clearance = work_.site().map.clearance(Vec2(near.x, near.y)) - b.desc().base.radius;
        if (drive_route(work_.far_route(), true, near, clearance)) {
          step_ = 1;
          work_.back_on_near_side();  // a second approach (after a set-down) starts from here
        }
        return;
      }
      if (step_ <= 1) {
        if (drive_to(goal, 0.02)) step_ = 10;
        return;
      }
      // Arrived: solve the arm for where the base really is (odometry, not the plan).
      if (step_ == 10) {
        if (fw_.job_running()) return;
        work_.request(MissionWork::Kind::motions);
        if (fw_.start_job(&work_).ok()) step_ = 11;
        return;
      }
      if (job_finished("motions")) enter(MissionState::pregrasp);
      return;
    }
    case MissionState::pregrasp: {
      const GraspMotion& m = work_.motion();
      if (!entered_) {
        (void)b.gripper().command(b.gripper().model().max_opening, 0);
        step_ = m.has_above ? 0 : 1;
        if (!command_arm(m.has_above ? m.above : m.pre, "pre-grasp")) return;
        entered_ = true;
      }
      if (!arm_at(arm_goal_) || b.gripper().state().moving) return;
      if (step_ == 0) {
        step_ = 1;
        command_arm(m.pre, "pre-grasp");
        return;
      }
      if (step_ == 1) {
        // At the pre-grasp, 10 cm back: the jaws close to the opening the planner checked the
        // approach with (the way here was checked fully open).
        step_ = 2;
        (void)b.gripper().command(m.opening, 0);
        return;
      }
      enter(MissionState::approach);
      return;
    }
    case MissionState::approach: {
      const GraspMotion& m = work_.motion();
      if (!entered_) {
        if (!command_arm(m.approach[static_cast<std::size_t>(std::min(step_, kApproachSteps - 1))], "approach")) return;
        entered_ = true;
      }
      if (!arm_at(arm_goal_)) return;
      if (++step_ < kApproachSteps) {
        command_arm(m.approach[static_cast<std::size_t>(step_)], "approach");
        return;
      }
      enter(MissionState::close);
      return;
    }
    case MissionState::close: {
      if (!entered_) {
        if (Status s = b.gripper().command(0, b.gripper().model().max_force); !s) {
          fail(s.code(), "close: gripper refused: %s", s.message());
          return;
        }
        entered_ = true;
      }
      const hal::GripperState g = b.gripper().state();
      if (g.contact[0] && g.contact[1] && g.force[0] > 0) {
        enter(MissionState::weigh);
      } else if (!g.moving && in_state_s() > 0.5) {
        fail(Err::infeasible, "close: the jaws closed on nothing (width %.1f mm, contact %d,%d)", g.width * 1000,
             g.contact[0] ? 1 : 0, g.contact[1] ? 1 : 0);
      }
      return;
    }
    case MissionState::weigh:
      step_weigh();
      return;
    case MissionState::replan:
      step_replan();
      return;
    case MissionState::set_down:
      step_set_down();
      return;
    case MissionState::lift:
      if (!holding()) {
        fail(Err::hardware, "lift: object slipped out of the hand while lifting (contact lost)");
        return;
      }
      if (follow(work_.motion().lift, "lift")) enter(MissionState::verify);
      return;
    case MissionState::verify: {
      const hal::GripperState g = b.gripper().state();
      if (holding()) {
        fw_.emit("mission verify held width=%.1fmm force=%.1fN", g.width * 1000, g.force[0]);
        enter(MissionState::carry);
      } else {
        fail(Err::hardware, "verify: object not in the hand after the lift (contact %d,%d width %.1f mm): dropped",
             g.contact[0] ? 1 : 0, g.contact[1] ? 1 : 0, g.width * 1000);
      }
      return;
    }
    case MissionState::carry:
      step_carry();
      return;
    case MissionState::handover:
      step_handover();
      return;
    case MissionState::store:
      if (work_.reused()) {
        enter(MissionState::done);
        fw_.emit("mission done reused=%s t=%.3f", work_.library_hit()->id, static_cast<double>(now() - started_us_) * 1e-6);
        return;
      }
      if (!start_work(MissionWork::Kind::store)) return;
      if (!work_.done()) return;
      if (!work_.result().ok()) {
        // The object is with the person: the mission did its job; the library keeps its
        // previous entries (write_atomic) and the error is reported.
        error_ = work_.result().error();
        fw_.emit("mission warning library store failed: error:%d %s", static_cast<int>(error_.code), error_.text);
      } else {
        fw_.emit("mission store %s", work_.detail());
      }
      enter(MissionState::done);
      fw_.emit("mission done stored=%s t=%.3f", work_.stored() ? work_.stored()->id : "none",
               static_cast<double>(now() - started_us_) * 1e-6);
      return;
    default:
      return;
  }
}

// ---- weighing ---------------------------------------------------------------------------------
bool Mission::average_torque(kin::TorqueReading& into) {
  const hal::ArmState a = fw_.board().arm().state();
  const double t = static_cast<double>(now() - mark_us_) * 1e-6;
  if (t >= kWeighAverageFromS) {
    ++tau_readings_;
    if (a.has_torque) {
      for (int j = 0; j < kArmJoints; ++j) into.tau[static_cast<std::size_t>(j)] += a.tau[static_cast<std::size_t>(j)];
      ++tau_samples_;
    }
  }
  if (t < kWeighSettleS) return false;
  if (tau_samples_ > 0)
    for (double& v : into.tau) v /= tau_samples_;
  into.q = a.q;
  return true;
}

void Mission::weigh_without_torque(const char* when) {
  ++weigh_.count;
  weigh_.measured = false;
  std::snprintf(weigh_.note, sizeof weigh_.note, "failed: joint torque in %d of %d readings %s", tau_samples_,
                tau_readings_, when);
  fw_.emit("mission weigh %s (the mass is not checked, carrying on as planned)", weigh_.note);
}

void Mission::step_weigh() {
  const hal::ArmState a = fw_.board().arm().state();
  switch (step_) {
    case 0:
      if (!entered_) {
        entered_ = true;
        mark_us_ = now();
        tau_samples_ = tau_readings_ = 0;
        before_lift_ = kin::TorqueReading{};
        if (!a.has_torque) {
          ++weigh_.count;
          weigh_.measured = false;
          std::snprintf(weigh_.note, sizeof weigh_.note, "skipped: the arm measures no joint torque");
          fw_.emit("mission weigh skipped: the arm measures no joint torque (the mass is not checked)");
          enter(MissionState::lift);
          return;
        }
      }
      if (!average_torque(before_lift_)) return;
      if (torque_short()) {
        weigh_without_torque("on the desk");
        enter(MissionState::lift);
        return;
      }
      step_ = 1;
      return;
    case 1: {
      JointPath up = work_.motion().lift;
      up.count = std::min(up.count, kWeighLiftSteps);
      if (!follow(up, "weighing lift")) return;
      step_ = 2;
      mark_us_ = now();
      tau_samples_ = tau_readings_ = 0;
      lifted_ = kin::TorqueReading{};
      return;
    }
    case 2:
      if (!average_torque(lifted_)) return;
      if (torque_short()) {
        weigh_without_torque("lifted");
        continue_lift();
        return;
      }
      decide_on_weight();
      return;
    default:
      return;
  }
}

void Mission::continue_lift() {
  enter(MissionState::lift);
  path_step_ = std::min(work_.motion().lift.count, kWeighLiftSteps);  // those are reached
}

void Mission::decide_on_weight() {
  hal::Board& b = fw_.board();
  const hal::BoardDesc& d = b.desc();
  const GraspMotion& m = work_.motion();
  const double max_force = b.gripper().model().max_force;
  ++weigh_.count;
  weigh_.model_mass = work_.planned_mass();
  weigh_.hold_mass = m.grasp.hold_mass;
  weigh_.force = max_force;  // as closed, until the mass is known
  // The arm's own weight as fitted during the capture (the nominal one without enough postures).
  weigh_.fit_postures = arm_weight_.postures() >= kin::ArmWeightFit::kMinPostures ? arm_weight_.postures() : 0;
  auto est = kin::estimate_payload(arm_weight_.calibrated(d.arm), before_lift_, lifted_,
                                   d.gripper.flange_to_tip - 0.5 * d.gripper.pad_length);
  if (!est) {
    weigh_.measured = false;
    std::snprintf(weigh_.note, sizeof weigh_.note, "failed: %.140s", est.error().text);
    fw_.emit("mission weigh failed: %s (carrying on as planned)", est.error().text);
    continue_lift();
    return;
  }
  weigh_.measured = true;
  weigh_.estimate = *est;
  const double kg = est->mass;
  char model[48], hold[48];
  if (weigh_.model_mass > 0)
    std::snprintf(model, sizeof model, "%s %.3f kg", work_.reused() ? "stored" : replanned_ ? "weighed" : "model",
                  weigh_.model_mass);
  else std::snprintf(model, sizeof model, "model unknown: library grasps");
  if (weigh_.hold_mass > 0) std::snprintf(hold, sizeof hold, ", grasp planned to hold %.3f kg", weigh_.hold_mass);
  else hold[0] = '\0';
  fw_.emit("mission weigh mass=%.3f kg (%s%s) sigma=%.3f kg com_offset=%.0f,%.0f mm residual=%.3f Nm arm_fit=%d",
           kg, model, hold, est->mass_sigma, est->com_offset.x() * 1000, est->com_offset.y() * 1000, est->residual_rms,
           weigh_.fit_postures);
  // Squeezed harder for a heavier object than planned, in proportion, up to the gripper's limit.
  weigh_.force = kGripForce;
  if (weigh_.model_mass > 0 && kg > weigh_.model_mass) weigh_.force = std::min(max_force, kGripForce * kg / weigh_.model_mass);
  const bool over = weigh_.hold_mass > 0 && kg > weigh_.hold_mass * (1 + kWeighMargin);
  if (over) weigh_.force = max_force;  // while it is re-planned for, or set back down
  (void)b.gripper().command(0, weigh_.force);  // from the full force it was lifted at
  if (over && !replanned_) {
    replanned_ = true;
    std::snprintf(weigh_.note, sizeof weigh_.note, "over the grasp's %.3f kg: re-planning for %.3f kg", weigh_.hold_mass, kg);
    fw_.emit("mission weigh %s", weigh_.note);
    work_.set_plan_mass(kg);
    enter(MissionState::replan);
    return;
  }
  if (over) {
    // Weighed again on the grasp planned for the first weighing and over its rating too.
    std::snprintf(weigh_.note, sizeof weigh_.note, "over the re-grasp's %.3f kg as well: setting it down", weigh_.hold_mass);
    fw_.emit("mission weigh %s", weigh_.note);
    set_down_and_fail(Error::make(Err::infeasible, "weigh: %.3f kg, over the re-grasp's %.3f kg too: set down where it stood", kg,
                                  weigh_.hold_mass));
    return;
  }
  std::snprintf(weigh_.note, sizeof weigh_.note, "within what the grasp holds, squeezing at %.0f N", weigh_.force);
  fw_.emit("mission weigh %s", weigh_.note);
  continue_lift();
}

void Mission::set_down_and_fail(const Error& why) {
  give_up_ = why;
  enter(MissionState::set_down);
}

void Mission::step_replan() {
  if (step_ == 0) {
    if (fw_.job_running()) return;
    work_.request(MissionWork::Kind::plan);
    if (fw_.start_job(&work_).ok()) step_ = 1;
    return;
  }
  if (!work_.done()) return;
  if (work_.detail()[0]) fw_.emit("mission replan %s", work_.detail());
  const double kg = weigh_.estimate.mass;
  if (!work_.result().ok()) {
    // No planned grasp holds the weighed mass: not carried on one rated below it (it may hold
    // lifted and still, and slip at the carry's turn or the person's tug); set back down where
    // it stood, and the mission ends with the reason.
    std::snprintf(weigh_.replan, sizeof weigh_.replan, "weighed %.3f kg over the grasp's %.3f kg: %.120s: set down", kg,
                  weigh_.hold_mass, work_.result().message());
    fw_.emit("mission replan %s", weigh_.replan);
    if (work_.result().code() == Err::infeasible)
      set_down_and_fail(Error::make(Err::infeasible, "weigh: no grasp holds the weighed %.3f kg (the one held is rated %.3f kg): set down",
                                    kg, weigh_.hold_mass));
    else
      set_down_and_fail(Error::make(work_.result().code(), "weigh: re-plan for %.3f kg: %.80s", kg, work_.result().message()));
    return;
  }
  const grasp::Grasp& g = work_.grasps()[0];
  const grasp::Grasp& held = work_.motion().grasp;
  const double cos_same = std::cos(deg2rad(kSameGraspDeg));
  if ((g.center - held.center).norm() < kSameGraspM && g.approach.dot(held.approach) > cos_same &&
      std::abs(g.closing.dot(held.closing)) > cos_same) {
    std::snprintf(weigh_.replan, sizeof weigh_.replan,
                  "weighed %.3f kg over the grasp's %.3f kg: the best of %d grasps for it (F=%.3f, holds %.3f kg) is the one "
                  "in the hand: kept at %.0f N",
                  kg, weigh_.hold_mass, static_cast<int>(work_.grasps().size()), g.F, g.hold_mass, weigh_.force);
    fw_.emit("mission replan %s", weigh_.replan);
    continue_lift();
    return;
  }
  std::snprintf(weigh_.replan, sizeof weigh_.replan,
                "weighed %.3f kg over the grasp's %.3f kg: set down for the best of %d grasps for it (F=%.3f, holds %.3f kg)", kg,
                weigh_.hold_mass, static_cast<int>(work_.grasps().size()), g.F, g.hold_mass);
  fw_.emit("mission replan %s", weigh_.replan);
  enter(MissionState::set_down);
}

void Mission::step_set_down() {
  hal::Board& b = fw_.board();
  const GraspMotion& m = work_.motion();
  switch (step_) {
    case 0:
      // Back down the postures of the weighing lift to the grasp posture.
      down_ = JointPath{};
      for (int i = std::min(m.lift.count, kWeighLiftSteps) - 2; i >= 0; --i)
        down_.q[static_cast<std::size_t>(down_.count++)] = m.lift.q[static_cast<std::size_t>(i)];
      down_.q[static_cast<std::size_t>(down_.count++)] = m.approach[kApproachSteps - 1];
      path_step_ = 0;
      step_ = 1;
      [[fallthrough]];
    case 1:  // the object still in the hand (tick() judges a drop)
      if (!follow(down_, "set-down")) return;
      // Opened as far as the way out (the approach backwards) was checked for, not fully.
      (void)b.gripper().command(m.opening, 0);
      step_ = 2;
      return;
    case 2: {
      const hal::GripperState g = b.gripper().state();
      if (g.moving || g.contact[0] || g.contact[1]) return;
      // Out the way the hand came in: the approach backwards, the pre-grasp (and above it).
      down_ = JointPath{};
      for (int k = kApproachSteps - 2; k >= 0; --k) down_.q[static_cast<std::size_t>(down_.count++)] = m.approach[static_cast<std::size_t>(k)];
      down_.q[static_cast<std::size_t>(down_.count++)] = m.pre;
      if (m.has_above) down_.q[static_cast<std::size_t>(down_.count++)] = m.above;
      path_step_ = 0;
      step_ = 3;
      return;
    }
    case 3:
      if (!follow(down_, "retreat")) return;
      if (give_up_.code == Err::ok) {
        enter(MissionState::stow);  // then to the new grasp's base pose, as the first time
        return;
      }
      if (!command_arm(b.desc().arm_home, "home")) return;
      step_ = 4;
      return;
    case 4:
      // Folded, the object standing where it stood: the mission ends with the reason.
      if (!arm_at(b.desc().arm_home)) return;
      fail(give_up_.code, "%s", give_up_.text);
      return;
    default:
      return;
  }
}

void Mission::describe_weighing(char* out, std::size_t n) const {
  if (weigh_.count == 0) {
    std::snprintf(out, n, "weigh none (nothing weighed this mission)");
  } else if (!weigh_.measured) {
    std::snprintf(out, n, "weigh count=%d %s", weigh_.count, weigh_.note);
  } else {
    const kin::PayloadEstimate& e = weigh_.estimate;
    std::snprintf(out, n,
                  "weigh count=%d mass=%.3fkg sigma=%.3fkg model=%.3fkg hold=%.3fkg com_offset=%.1f,%.1fmm residual=%.3fNm "
                  "arm_fit=%d force=%.1fN %s",
                  weigh_.count, e.mass, e.mass_sigma, weigh_.model_mass, weigh_.hold_mass, e.com_offset.x() * 1000,
                  e.com_offset.y() * 1000, e.residual_rms, weigh_.fit_postures, weigh_.force, weigh_.note);
  }
}

void Mission::track_frames() {
  // The slot is free: the frame's job has just finished. Should it not be, the frame is tracked
  // when the next one is asked for (capture_frame catches up first).
  work_.request(MissionWork::Kind::track);
  (void)fw_.start_job(&work_);
}

void Mission::step_capture() {
  const capture::CapturePlan& views = work_.views();
  switch (step_) {
    case 0:
      if (fw_.job_running()) return;
      work_.request(MissionWork::Kind::capture_plan);
      if (fw_.start_job(&work_).ok()) step_ = 1;
      return;
    case 1:
      if (!job_finished("capture_plan")) return;
      if (views.count == 0) {  // a far leg without reachable viewpoints
        work_.drop_current_leg();
        enter(MissionState::model);
        return;
      }
      step_ = 2;
      view_ = 0;
      entered_ = false;
      [[fallthrough]];
    case 2: {  // move to the view
      const int v = view_;
      if (!entered_) {
        if (!command_arm(views.views[static_cast<std::size_t>(v)].q, "viewpoint")) return;
        entered_ = true;
      }
      if (!arm_at(arm_goal_)) return;
      step_ = 3;
      arm_goal_settle_us_ = now();
      return;
    }
    case 3: {  // settle, then ask for the frame
      if (static_cast<double>(now() - arm_goal_settle_us_) * 1e-6 < kSettleS || fw_.job_running()) return;
      work_.request(MissionWork::Kind::capture_frame);
      if (!fw_.start_job(&work_).ok()) return;
      step_ = 4;
      // The arm still, the hand empty: a posture for the fit of the arm's own weight.
      if (const hal::ArmState a = fw_.board().arm().state(); a.has_torque)
        arm_weight_.add(fw_.board().desc().arm, kin::TorqueReading{a.q, a.tau});
      return;
    }
    case 4: {
      if (!work_.done()) return;
      const int v = view_;
      if (!work_.result().ok()) {
        // A dropped frame is retried; anything else (black frames, no renderer) ends it.
        if (work_.result().code() == Err::hardware && ++frame_retries_ <= kFrameRetries) {
          fw_.emit("mission capture view=%d retry=%d (%s)", v, frame_retries_, work_.result().message());
          step_ = 3;
          return;
        }
        fail(work_.result().code(), "capture view %d: %s", v, work_.result().message());
        return;
      }
      frame_retries_ = 0;
      if (v == 0 && work_.leg() == 0 && work_.detail()[0]) fw_.emit("mission capture %s", work_.detail());
      if (v == 0 && work_.leg() == 0 && work_.reused()) {
        fw_.emit("mission library hit %s similarity=%.2f: modeling skipped", work_.library_hit()->id,
                 work_.hit_similarity());
        enter(MissionState::plan);
        return;
      }
      if (v + 1 < views.count) {
        view_ = v + 1;
        entered_ = false;
        step_ = 2;
        track_frames();  // while the arm moves to the next viewpoint
        return;
      }
      fw_.emit("mission capture leg=%d frames=%d camera_failures=%d", work_.leg(), work_.frames(), work_.camera_failures());
      if (work_.leg() + 1 < work_.legs()) {
        track_frames();  // while the base drives to the far standoff
        work_.set_leg(work_.leg() + 1);
        enter(MissionState::drive_standoff);  // the arm folds before the base moves
        return;
      }
      enter(MissionState::model);
      return;
    }
    default:
      return;
  }
}

void Mission::step_carry() {
  hal::Board& b = fw_.board();
  if (!holding()) {
    const hal::GripperState g = b.gripper().state();
    fail(Err::hardware, "carry: object dropped (slipped) on the way: contact %d,%d width %.1f mm", g.contact[0] ? 1 : 0,
         g.contact[1] ? 1 : 0, g.width * 1000);
    return;
  }
  switch (step_) {
    case 0:
      if (!follow(work_.motion().carry, "carry")) return;
      step_ = 1;
      [[fallthrough]];
    case 1:
      // Back away from the desk before turning.
      if (!fw_.command_base(-0.2, 0, 1.0).ok()) return;
      mark_us_ = now();
      step_ = 2;
      return;
    case 2: {
      if (static_cast<double>(now() - mark_us_) * 1e-6 < 1.3) return;
      const Pose2 here = b.wheels().odometry().pose;
      const Vec2 person = work_.site().person;
      Vec2 dir = Vec2(here.x, here.y) - person;
      if (dir.norm() < 1e-6) dir = Vec2(1, 0);
      const Vec2 at = person + kHandoverDistance * dir.normalized();
      handover_goal_ = Pose2{at.x(), at.y(), std::atan2(person.y() - at.y(), person.x() - at.x())};
      step_ = 3;
      return;
    }
    case 3: {
      const double c = work_.site().map.clearance(Vec2(handover_goal_.x, handover_goal_.y)) - b.desc().base.radius;
      if (drive_to(handover_goal_, c)) enter(MissionState::handover);
      return;
    }
    default:
      return;
  }
}

void Mission::step_handover() {
  hal::Board& b = fw_.board();
  switch (step_) {
    case 0:
      if (!holding()) break;
      if (!follow(work_.motion().handover, "handover")) return;
      step_ = 1;
      [[fallthrough]];
    case 1:
      if (!holding()) break;
      mark_us_ = now();
      step_ = 2;
      fw_.emit("mission handover offered: waiting %.1f s for the person to take hold", kHoldForPersonS);
      return;
    case 2:
      // No wrist force sensor on this robot: the person is given a fixed time to take hold.
      if (!holding()) break;
      if (static_cast<double>(now() - mark_us_) * 1e-6 < kHoldForPersonS) return;
      (void)b.gripper().command(b.gripper().model().max_opening, 0);
      mark_us_ = now();
      step_ = 3;
      return;
    case 3: {
      const hal::GripperState g = b.gripper().state();
      if (g.contact[0] || g.contact[1] || g.moving) return;
      if (!command_arm(b.desc().arm_home, "home")) return;
      fw_.emit("mission handover released");
      enter(MissionState::store);
      return;
    }
    default:
      return;
  }
  const hal::GripperState g = b.gripper().state();
  fail(Err::hardware, "handover: object dropped before the person took it (contact %d,%d)", g.contact[0] ? 1 : 0,
       g.contact[1] ? 1 : 0);
}

void Mission::describe(char* out, std::size_t n) const {
  const double total = state_ == MissionState::idle ? 0 : static_cast<double>(now() - started_us_) * 1e-6;
  char err[160];
  if (error_.code == Err::ok && error_.text[0] == '\0') std::snprintf(err, sizeof err, "none");
  else if (error_.code == Err::ok) std::snprintf(err, sizeof err, "%s", error_.text);
  else std::snprintf(err, sizeof err, "error:%d %s", static_cast<int>(error_.code), error_.text);
  std::snprintf(out, n, "state=%s%s t=%.3f views=%d frames=%d points=%zu grasps=%zu reused=%s last_error=%s",
                mission_state_name(state_), paused_ ? "(paused)" : "", total, work_.views().count, work_.frames(),
                work_.points(), work_.grasps().size(), work_.library_hit() ? work_.library_hit()->id : "no", err);
}

}  // namespace magpie::fw
