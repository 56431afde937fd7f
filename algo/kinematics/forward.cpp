#include "algo/kinematics/forward.hpp"

#include <cmath>

namespace magpie::kin {

Pose3 dh_transform(const DhJoint& j, double q) {
  Pose3 t = Pose3::Identity();
  t.rotate(Eigen::AngleAxisd(j.alpha, Vec3::UnitX()));
  t.translate(Vec3(j.a, 0, 0));
  t.rotate(Eigen::AngleAxisd(q + j.theta_offset, Vec3::UnitZ()));
  t.translate(Vec3(0, 0, j.d));
  return t;
}

LinkFrames link_frames(const ArmModel& arm, const JointVector& q) {
  LinkFrames f;
  f[0] = Pose3::Identity();
  for (int i = 0; i < kArmJoints; ++i) f[i + 1] = f[i] * dh_transform(arm.joints[i], q[i]);
  return f;
}

Pose3 flange_pose(const ArmModel& arm, const JointVector& q) { return link_frames(arm, q)[kArmJoints]; }

Eigen::Matrix<double, 6, 6> jacobian(const ArmModel& arm, const JointVector& q) {
  const LinkFrames f = link_frames(arm, q);
  const Vec3 pe = f[kArmJoints].translation();
  Eigen::Matrix<double, 6, 6> j;
  for (int i = 0; i < kArmJoints; ++i) {
    // In modified DH joint i rotates about z of frame i (after its own alpha/a).
    const Vec3 z = f[i + 1].linear().col(2);
    const Vec3 p = f[i + 1].translation();
    j.block<3, 1>(0, i) = z.cross(pe - p);
    j.block<3, 1>(3, i) = z;
  }
  return j;
}

double manipulability(const ArmModel& arm, const JointVector& q) {
  const auto j = jacobian(arm, q);
  const double det = (j * j.transpose()).determinant();
  return det > 0 ? std::sqrt(det) : 0.0;
}

bool within_limits(const ArmModel& arm, const JointVector& q) {
  for (int i = 0; i < kArmJoints; ++i)
    if (!(q[i] >= arm.joints[i].lo && q[i] <= arm.joints[i].hi)) return false;
  return true;
}

}  // namespace magpie::kin
