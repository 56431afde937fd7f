// F3's machinery: numerical inverse kinematics (damped least squares with joint limits,
// several seeds) and the choice of a base pose the scene allows, scored by manipulability.
#pragma once
#include <array>
#include <limits>
#include <span>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/grasp/manip_bound.hpp"

namespace magpie::grasp {

// Where the base may stand: on the floor in front of the desk (x <= desk_edge_x - radius -
// clearance), facing +x, clear of round obstacles.
struct Scene {
  double desk_edge_x = 0;  // world x of the desk's front edge
  double floor_z = 0;
  double clearance = 0.02;
  std::array<double, 3> base_offsets_y{0.0, -0.15, 0.15};  // lateral offsets tried, from the target
  struct Obstacle {
    double x, y, r;
  };
  std::array<Obstacle, 8> obstacles{};
  int obstacle_count = 0;
  // The desk top (world z; the planner sets it from the model's table_z). With a finite value
  // a posture whose arm links (capsules, ArmModel::link_radius plus link_clearance) come
  // nearer the desk than that is no solution: the desk is everything beyond desk_edge_x below
  // this height (its far and side edges are not known here, so the test is conservative).
  double desk_top_z = -std::numeric_limits<double>::infinity();
  double link_clearance = 0.005;
};

// Whether posture q (from a base pose whose arm base frame is `arm_world`) keeps every arm
// link capsule clear of the scene's desk (see Scene::desk_top_z).
bool arm_clear_of_desk(const ArmModel& arm, const Scene& scene, const Pose3& arm_world, const JointVector& q);

struct IkParams {
  int max_iterations = 40;
  double damping = 0.04;      // lambda of DLS
  double pos_tol = 1e-3;      // [m]
  double rot_tol = 1e-2;      // [rad]
  double max_step = 0.35;     // [rad] per iteration
};

// Solves flange pose `target` (arm base frame) from each seed in turn; the first solution
// within the limits wins. Err::infeasible when none converges.
Result<JointVector> solve_ik(const ArmModel& arm, const Pose3& target, std::span<const JointVector> seeds,
                             const IkParams& p);

struct Reach {
  double manipulability = 0;  // at the grasp
  Pose2 base;
  JointVector q{};          // grasp joint solution
  JointVector q_pre{};      // pre-grasp joint solution
};

// Best base pose for a grasp (flange poses in the world, pre-grasp first on the way in):
// the grasp and pre-grasp must both solve with the arm clear of the desk; the highest
// manipulability at the grasp wins.
// `warm` (may be null) seeds the solver before the nominal postures. The planner passes null
// so that a grasp's F3 does not depend on the order grasps are evaluated in.
Result<Reach> best_reach(const ArmModel& arm, const BaseModel& base, const Scene& scene, const Pose3& grasp,
                         const Pose3& pregrasp, const JointVector* warm, const IkParams& p);

// An upper bound on best_reach's manipulability for this grasp, from the table: the max over
// the same base poses best_reach tries (blocked and out-of-reach ones skipped as it does) of
// the bound at the grasp flange pose in each arm frame. 0 when best_reach can try none;
// +infinity when some pose is outside the table.
double reach_upper_bound(const ArmModel& arm, const BaseModel& base, const Scene& scene, const ManipBound& bound,
                         const Pose3& grasp);

// Arm base frame in the world for a base pose.
Pose3 arm_base_in_world(const ArmModel& arm, const Scene& scene, const Pose2& base);

// The largest manipulability over a fixed deterministic sample of joint space: F3's scale.
// A board constant in effect: compute once per arm, not per plan.
double reference_manipulability(const ArmModel& arm);

}  // namespace magpie::grasp
