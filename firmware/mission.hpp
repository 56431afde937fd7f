// The pick-and-carry mission: told only where an object stands, the robot drives to it, circles
// it with the wrist camera, models it, plans a grasp, picks it up, carries it to the person,
// hands it over and stores what it learnt in the object library.
//
// A state machine stepped by the "mission" control task (bounded work, no heap); everything
// long or allocating (site map, capture frames, modeling, planning, library files) runs in the
// mission's background job (mission_work.hpp). Every state has a timeout and a failure reason;
// an emergency stop pauses it (timeouts frozen), `~` resumes it where it stopped.
#pragma once
#include <cstdint>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/kinematics/payload.hpp"
#include "firmware/command.hpp"
#include "firmware/mission_work.hpp"

namespace magpie::fw {

class Firmware;

enum class MissionState {
  idle,
  prepare,         // job: site map, library, standoff pose, capture plan
  drive_standoff,  // potential field to the standoff pose facing the object
  capture,         // arm through the capture plan, a frame per viewpoint; then again from the
                   // far standoff (drive_standoff, capture) when the map leaves room there
  model,           // job: images + arm poses -> oriented points
  plan,            // job: oriented points -> ranked grasps with base poses
  stow,            // arm folded before the base moves
  drive_grasp,     // to the chosen grasp's base pose
  pregrasp,        // 10 cm back along the approach
  approach,        // in to the grasp
  close,
  weigh,           // still, lifted a few cm, still again: the held object's mass from the joint torques
  replan,          // job: the grasps planned again for the weighed mass (the object held meanwhile)
  set_down,        // the object back where it stood, the hand out the way it came (then stow)
  lift,
  verify,
  carry,           // arm to the carry pose, back off, drive to the person
  handover,        // extend, let the person take hold, open
  store,           // job: model + grasps into the library
  done,
  failed,
  aborted,
};
const char* mission_state_name(MissionState s);
constexpr int kMissionStates = static_cast<int>(MissionState::aborted) + 1;

// The last weighing of the held object (`mission weigh`, `mission status`).
struct Weighing {
  int count = 0;                 // weighings this mission (a re-grasp weighs again)
  bool measured = false;         // the last one gave an estimate
  char note[160] = "none";       // why not, or what was done about it
  kin::PayloadEstimate estimate;
  double model_mass = 0;         // the mass the grasp was planned for [kg] (0: library grasps without one)
  double hold_mass = 0;          // what the planner's hold check allowed that grasp [kg] (0: unknown)
  double force = 0;              // the squeeze after weighing, per finger [N]
  int fit_postures = 0;          // still postures the arm's own weight was fitted on (0: nominal)
  // The re-plan for a weighed mass over the grasp's rating (at most one a mission): what it
  // found and what was done (`mission status` keeps it after the re-grasp's own weighing).
  char replan[200] = "none";
};

class Mission {
 public:
  explicit Mission(Firmware& fw);
  CommandGroup commands();

  Status start(const Vec3& object);
  void abort(const char* why);
  void tick();  // the "mission" task body

  MissionState state() const { return state_; }
  bool finished() const {
    return state_ == MissionState::done || state_ == MissionState::failed || state_ == MissionState::aborted;
  }
  bool active() const { return state_ != MissionState::idle && !finished(); }
  const Error& last_error() const { return error_; }
  double state_seconds(MissionState s) const { return static_cast<double>(state_us_[static_cast<int>(s)]) * 1e-6; }
  bool reused_library() const { return work_.reused(); }
  MissionWork& work() { return work_; }
  Firmware& firmware() { return fw_; }
  ObjectLibrary& library() { return work_.library(); }
  void describe(char* out, std::size_t n) const;
  const Weighing& weighing() const { return weigh_; }
  void describe_weighing(char* out, std::size_t n) const;

 private:
  void enter(MissionState s);
  void fail(Err code, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  std::uint64_t now() const;
  double in_state_s() const;
  bool timed_out(double seconds, const char* what);
  // Motion helpers: return true when arrived; fail() the mission on a fault.
  bool arm_at(const JointVector& q);
  // Steps along a path, one posture at a time; true once the last one is reached.
  bool follow(const JointPath& path, const char* what);
  bool command_arm(const JointVector& q, const char* what);
  // pass_through: true within kWaypointReachedM of goal's position, without stopping there.
  bool drive_to(const Pose2& goal, double final_clearance, bool pass_through = false);
  // Along a route's waypoints (or back along them), then to `goal`; true once there.
  bool drive_route(const nav::Route& route, bool reverse, const Pose2& goal, double final_clearance);
  bool job_finished(const char* what);
  bool holding() const;
  void step_state();
  void step_capture();
  void track_frames();  // the mission's job tracks the frames captured so far
  void step_carry();
  void step_handover();
  void step_weigh();
  void step_replan();
  void step_set_down();
  // Sums the arm's measured torques from kWeighAverageFromS into the state (false: still settling);
  // a tick whose reading the arm does not vouch for (has_torque false) is left out and counted.
  bool average_torque(kin::TorqueReading& into);
  // Fewer than half the window's readings had torque: the weighing is given up, said in a line.
  bool torque_short() const { return tau_samples_ == 0 || 2 * tau_samples_ < tau_readings_; }
  void weigh_without_torque(const char* when);
  void decide_on_weight();
  void set_down_and_fail(const Error& why);  // the object back where it stood, then fail(why)
  void continue_lift();  // the rest of the lift path from the weighing height

  Firmware& fw_;
  MissionWork work_;
  MissionState state_ = MissionState::idle;
  Error error_;
  Vec3 object_ = Vec3::Zero();
  std::uint64_t started_us_ = 0;      // mission start
  std::uint64_t state_start_us_ = 0;  // current state's start (shifted by pauses)
  std::uint64_t state_us_[kMissionStates] = {};
  bool entered_ = false;   // the state's entry action ran (again after a resume)
  bool paused_ = false;
  std::uint64_t paused_at_us_ = 0;
  int step_ = 0;           // sub-step within a state (viewpoint, waypoint, phase)
  int path_step_ = 0;      // postures of the state's path reached (follow)
  int route_step_ = 0;     // route waypoints passed (drive_route)
  std::uint64_t mark_us_ = 0;  // a state's time mark (shifted by pauses)
  int view_ = 0;               // capture: the viewpoint being taken
  JointVector arm_goal_{};
  std::uint64_t arm_goal_settle_us_ = 0;
  int frame_retries_ = 0;
  Pose2 handover_goal_;
  std::uint64_t wait_timeout_us_ = 0;  // `mission wait`
  Weighing weigh_;
  kin::TorqueReading before_lift_, lifted_;
  kin::ArmWeightFit arm_weight_;  // the arm's own weight, fitted at the capture's still viewpoints
  int tau_samples_ = 0;
  int tau_readings_ = 0;  // the averaging window's ticks (tau_samples_ of them with torque)
  bool replanned_ = false;  // once a mission: the weighed mass was planned for
  JointPath down_;          // set_down: back to the grasp posture, then out along the approach
  // set_down then fail with this (no grasp holds the weighed mass): the object is left
  // standing where it was, the arm folded, rather than carried on a grasp rated below it.
  Error give_up_;
  friend struct MissionCommands;
};

}  // namespace magpie::fw
