#include "algo/grasp/reach.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "algo/kinematics/forward.hpp"

namespace magpie::grasp {
namespace {

// Nominal arm postures tried after the warm start: elbow up with the hand pointing down, and
// pointing forward. Values in the arm's joint coordinates (joint 1 faces the target).
JointVector nominal(int k, double yaw_to_target) {
  if (k == 0) return {yaw_to_target, -0.3, -1.0, 0.0, 1.3, 0.0};
  return {yaw_to_target, 0.2, -0.9, 0.0, 0.0, 0.0};
}

Eigen::Matrix<double, 6, 1> pose_error(const Pose3& target, const Pose3& cur) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - cur.translation();
  const Eigen::AngleAxisd aa(target.linear() * cur.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

}  // namespace

Result<JointVector> solve_ik(const ArmModel& arm, const Pose3& target, std::span<const JointVector> seeds,
                             const IkParams& p) {
  for (const JointVector& seed : seeds) {
    JointVector q = seed;
    for (int it = 0; it < p.max_iterations; ++it) {
      // One forward pass gives both the pose and the Jacobian (it was computed twice).
      const kin::LinkFrames frames = kin::link_frames(arm, q);
      const Pose3& cur = frames[kArmJoints];
      const Eigen::Matrix<double, 6, 1> e = pose_error(target, cur);
      if (e.head<3>().norm() < p.pos_tol && e.tail<3>().norm() < p.rot_tol) {
        if (kin::within_limits(arm, q)) return q;
        break;
      }
      const Eigen::Matrix<double, 6, 6> j = kin::jacobian(frames);
      const Eigen::Matrix<double, 6, 6> jjt =
          j * j.transpose() + p.damping * p.damping * Eigen::Matrix<double, 6, 6>::Identity();
      Eigen::Matrix<double, 6, 1> dq = j.transpose() * jjt.ldlt().solve(e);
      const double m = dq.cwiseAbs().maxCoeff();
      if (m > p.max_step) dq *= p.max_step / m;
      for (int i = 0; i < kArmJoints; ++i) {
        const DhJoint& jl = arm.joints[i];
        q[i] = std::clamp(q[i] + dq[i], jl.lo, jl.hi);  // limits respected throughout
      }
    }
  }
  return Error::make(Err::infeasible, "no IK solution from %zu seeds", seeds.size());
}

Pose3 arm_base_in_world(const ArmModel& arm, const Scene& scene, const Pose2& base) {
  Pose3 t = Pose3::Identity();
  t.linear() = Eigen::AngleAxisd(base.yaw, Vec3::UnitZ()).toRotationMatrix();
  t.translation() = Vec3(base.x + arm.mount_x * std::cos(base.yaw), base.y + arm.mount_x * std::sin(base.yaw),
                         scene.floor_z + arm.mount_height);
  return t;
}

namespace {

// Rough reach of the arm: sum of link lengths (a reject test before any iteration).
double arm_reach(const ArmModel& arm) {
  double reach = 0;
  for (const DhJoint& j : arm.joints) reach += std::abs(j.a) + std::abs(j.d);
  return reach;
}

// The base poses best_reach tries for a grasp, in order: in front of the desk, facing +x, at
// each lateral offset, unless an obstacle blocks it.
bool base_pose(const BaseModel& base_model, const Scene& scene, const Pose3& grasp, double dy, Pose2& b) {
  b.x = scene.desk_edge_x - base_model.radius - scene.clearance;
  b.y = grasp.translation().y() + dy;
  b.yaw = 0;
  for (int k = 0; k < scene.obstacle_count; ++k) {
    const auto& o = scene.obstacles[k];
    if (std::hypot(b.x - o.x, b.y - o.y) < o.r + base_model.radius) return false;
  }
  return true;
}

}  // namespace

double reach_upper_bound(const ArmModel& arm, const BaseModel& base_model, const Scene& scene,
                         const ManipBound& bound, const Pose3& grasp) {
  const double reach = arm_reach(arm);
  double best = 0;
  for (double dy : scene.base_offsets_y) {
    Pose2 b;
    if (!base_pose(base_model, scene, grasp, dy, b)) continue;
    const Pose3 tg = arm_base_in_world(arm, scene, b).inverse() * grasp;
    if ((tg.translation() - Vec3(0, 0, arm.joints[0].d)).norm() > reach) continue;
    best = std::max(best, bound.upper(tg.translation(), tg.linear().col(2)));
  }
  return best;
}

bool arm_clear_of_desk(const ArmModel& arm, const Scene& scene, const Pose3& arm_world, const JointVector& q) {
  if (!std::isfinite(scene.desk_top_z)) return true;
  const kin::LinkFrames f = kin::link_frames(arm, q);
  const double keep = arm.link_radius + scene.link_clearance;
  // Distance in the x-z plane from a point to the desk's cross-section {x >= edge, z <= top}:
  // convex in the point, so along a link's axis it has one minimum, which a ternary search
  // brackets to well under a millimetre.
  auto dist = [&](const Vec3& p) {
    return std::hypot(std::max(0.0, scene.desk_edge_x - p.x()), std::max(0.0, p.z() - scene.desk_top_z));
  };
  // Links 2..6 (link 1 stands inside the base), as the emulator's arm collision has them.
  for (int i = 1; i < kArmJoints; ++i) {
    const Vec3 a = arm_world * f[static_cast<std::size_t>(i)].translation();
    const Vec3 b = arm_world * f[static_cast<std::size_t>(i + 1)].translation();
    // Most links stand well above the desk top or in front of its edge: no search needed.
    if (std::min(a.z(), b.z()) >= scene.desk_top_z + keep || std::max(a.x(), b.x()) <= scene.desk_edge_x - keep) continue;
    double lo = 0, hi = 1;
    for (int k = 0; k < 30; ++k) {
      const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
      if (dist(a + m1 * (b - a)) <= dist(a + m2 * (b - a))) hi = m2;
      else lo = m1;
    }
    if (std::min({dist(a), dist(b), dist(a + 0.5 * (lo + hi) * (b - a))}) < keep) return false;
  }
  return true;
}

Result<Reach> best_reach(const ArmModel& arm, const BaseModel& base_model, const Scene& scene, const Pose3& grasp,
                         const Pose3& pregrasp, const JointVector* warm, const IkParams& p) {
  const double reach = arm_reach(arm);
  Reach best;
  bool found = false;
  for (double dy : scene.base_offsets_y) {
    Pose2 b;
    if (!base_pose(base_model, scene, grasp, dy, b)) continue;
    const Pose3 wb = arm_base_in_world(arm, scene, b);
    const Pose3 inv = wb.inverse();
    const Pose3 tg = inv * grasp, tp = inv * pregrasp;
    if ((tg.translation() - Vec3(0, 0, arm.joints[0].d)).norm() > reach) continue;
    const double yaw_t = std::atan2(tg.translation().y(), tg.translation().x());
    const JointVector seeds[3] = {warm ? *warm : nominal(0, yaw_t), nominal(0, yaw_t), nominal(1, yaw_t)};
    auto qg = solve_ik(arm, tg, std::span<const JointVector>(seeds).subspan(warm ? 0 : 1), p);
    if (!qg || !arm_clear_of_desk(arm, scene, wb, *qg)) continue;  // before the pre-grasp's solve
    // A base pose whose grasp cannot beat the best one so far is not taken whatever its
    // pre-grasp: no pre-grasp solve for it (the same answer, one solve fewer).
    const double w = kin::manipulability(arm, *qg);
    if (found && !(w > best.manipulability)) continue;
    const JointVector pre_seed[1] = {*qg};
    auto qp = solve_ik(arm, tp, pre_seed, p);
    if (!qp || !arm_clear_of_desk(arm, scene, wb, *qp)) continue;
    best.manipulability = w;
    best.base = b;
    best.q = *qg;
    best.q_pre = *qp;
    found = true;
  }
  if (!found) return Error::make(Err::infeasible, "grasp unreachable from every allowed base pose (or the arm would meet the desk)");
  return best;
}

double reference_manipulability(const ArmModel& arm) {
  std::uint64_t s = 0x9e3779b97f4a7c15ull;  // fixed seed: the scale must not vary run to run
  auto uniform = [&s]() {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  };
  auto clamp_q = [&arm](JointVector& q) {
    for (int i = 0; i < kArmJoints; ++i) q[i] = std::clamp(q[i], arm.joints[i].lo, arm.joints[i].hi);
  };
  double best = 0;
  JointVector best_q{};
  for (int k = 0; k < 2000; ++k) {
    JointVector q;
    for (int i = 0; i < kArmJoints; ++i) {
      const double lo = std::max(arm.joints[i].lo, -kPi), hi = std::min(arm.joints[i].hi, kPi);
      q[i] = lo + (hi - lo) * uniform();
    }
    const double w = kin::manipulability(arm, q);
    if (w > best) best = w, best_q = q;
  }
  // Random samples miss the peak: climb from the best one with shrinking random steps, so
  // that w / w_ref stays below 1 in practice and F3 keeps discriminating.
  for (double step = 0.3; step > 1e-3; step *= 0.7)
    for (int k = 0; k < 60; ++k) {
      JointVector q = best_q;
      for (int i = 0; i < kArmJoints; ++i) q[i] += step * (2 * uniform() - 1);
      clamp_q(q);
      const double w = kin::manipulability(arm, q);
      if (w > best) best = w, best_q = q;
    }
  return best;
}

}  // namespace magpie::grasp
