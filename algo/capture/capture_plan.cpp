#include "algo/capture/capture_plan.hpp"

#include <algorithm>
#include <cmath>

#include "algo/grasp/reach.hpp"
#include "algo/kinematics/forward.hpp"

namespace magpie::capture {

Pose3 look_at(const Vec3& eye, const Vec3& target) {
  const Vec3 z = (target - eye).normalized();
  Vec3 x = z.cross(Vec3::UnitZ());
  if (x.norm() < 1e-6) x = Vec3::UnitX();  // looking straight down: any right vector
  x.normalize();
  const Vec3 y = z.cross(x);  // image y points down (away from +z)
  Pose3 t = Pose3::Identity();
  t.linear().col(0) = x;
  t.linear().col(1) = y;
  t.linear().col(2) = z;
  t.translation() = eye;
  return t;
}

Pose3 camera_mount(const CameraModel& c) {
  Pose3 m = Pose3::Identity();
  m.translate(Vec3(c.mount_xyz[0], c.mount_xyz[1], c.mount_xyz[2]));
  m.rotate(Eigen::AngleAxisd(c.mount_rpy[2], Vec3::UnitZ()) * Eigen::AngleAxisd(c.mount_rpy[1], Vec3::UnitY()) *
           Eigen::AngleAxisd(c.mount_rpy[0], Vec3::UnitX()));
  return m;
}

Pose3 arm_base_pose(const ArmModel& arm, const Pose2& base) {
  Pose3 t = Pose3::Identity();
  t.translate(Vec3(base.x, base.y, 0));
  t.rotate(Eigen::AngleAxisd(base.yaw, Vec3::UnitZ()));
  t.translate(Vec3(arm.mount_x, 0, arm.mount_height));
  return t;
}

namespace {
constexpr double kPathSampleRad = 0.05;  // largest joint step between path samples checked
}  // namespace

Result<CapturePlan> plan_capture(const ArmModel& arm, const CameraModel& cam, const Pose2& base, const Vec3& object,
                                 double desk_top_z, const JointVector& seed, const CaptureParams& p) {
  CapturePlan plan;
  const Pose3 world_to_arm = arm_base_pose(arm, base).inverse(Eigen::Isometry);
  const Pose3 mount_inv = camera_mount(cam).inverse(Eigen::Isometry);
  // Azimuth 0 points from the object towards the base: the side the arm can reach.
  const double toward_base = std::atan2(base.y - object.y(), base.x - object.x());
  grasp::IkParams ik;
  ik.max_iterations = 60;
  const Pose3 arm_world = world_to_arm.inverse(Eigen::Isometry);
  // Every link origin from the second on, and the open fingertips, half the clearance above the
  // desk top (anywhere: the base stands facing the desk, so what is low is over or near it).
  auto clear_of_desk = [&](const JointVector& q) {
    const kin::LinkFrames frames = kin::link_frames(arm, q);
    for (int i = 2; i <= kArmJoints; ++i)
      if ((arm_world * frames[i].translation()).z() < desk_top_z + 0.5 * p.desk_clearance) return false;
    if (p.tip_reach > 0) {
      const Pose3 flange = arm_world * frames[kArmJoints];
      for (double side : {-1.0, 1.0})
        if ((flange * Vec3(side * p.tip_half_span, 0, p.tip_reach)).z() < desk_top_z + 0.5 * p.desk_clearance) return false;
    }
    return true;
  };
  JointVector last = seed;
  const int max_views = std::min(p.max_views, kMaxViewpoints);
  for (std::size_t e = 0; e < p.elevations_deg.size(); ++e) {
    const double el = deg2rad(p.elevations_deg[e]);
    for (int k = 0; k < p.per_ring && plan.count < max_views; ++k) {
      // Rings alternate direction so the arm sweeps back and forth instead of jumping.
      const int kk = (e % 2 == 0) ? k : p.per_ring - 1 - k;
      const double u = p.per_ring > 1 ? static_cast<double>(kk) / (p.per_ring - 1) : 0.5;
      const double az = toward_base + deg2rad(-p.half_arc_deg + 2.0 * p.half_arc_deg * u);
      const Vec3 eye = object + p.radius * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Pose3 camera = look_at(eye, object);
      const Pose3 flange_world = camera * mount_inv;
      if (eye.z() < desk_top_z + p.desk_clearance || flange_world.translation().z() < desk_top_z + p.desk_clearance) {
        ++plan.rejected_desk;
        continue;
      }
      const JointVector seeds[] = {last, seed};
      auto q = grasp::solve_ik(arm, world_to_arm * flange_world, seeds, ik);
      if (!q) {
        ++plan.rejected_unreachable;
        continue;
      }
      const double step = max_joint_travel(last, *q);
      if (p.max_joint_step > 0 && plan.count > 0 && step > p.max_joint_step) {
        ++plan.rejected_unreachable;
        continue;
      }
      if (!clear_of_desk(*q)) {
        ++plan.rejected_desk;
        continue;
      }
      // The arm moves joint-linearly from the previous viewpoint: a swing onto another IK
      // branch sweeps the hand down through the desk on the way, though both ends are clear.
      const int samples = static_cast<int>(std::ceil(step / kPathSampleRad));
      bool path_clear = true;
      for (int k = 1; k < samples && path_clear; ++k)
        path_clear = clear_of_desk(joint_lerp(last, *q, static_cast<double>(k) / samples));
      if (!path_clear) {
        ++plan.rejected_path;
        continue;
      }
      plan.views[static_cast<std::size_t>(plan.count++)] = Viewpoint{*q, camera};
      last = *q;
    }
  }
  if (plan.count < 4)
    return Error::make(Err::infeasible, "capture: %d viewpoints reachable (%d unreachable, %d too close to the desk)",
                       plan.count, plan.rejected_unreachable, plan.rejected_desk);
  return plan;
}

}  // namespace magpie::capture
