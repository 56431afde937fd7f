#include "algo/kinematics/forward.hpp"

#include <cmath>

namespace magpie::kin {

Pose3 dh_transform(const DhJoint& j, double q) {
  // RotX(alpha) TransX(a) RotZ(theta) TransZ(d) written out: the IK and the manipulability
  // table evaluate this millions of times, and composing Eigen rotations costs several times
  // the dozen multiplies below.
  const double ca = std::cos(j.alpha), sa = std::sin(j.alpha);
  const double ct = std::cos(q + j.theta_offset), st = std::sin(q + j.theta_offset);
  Pose3 t;
  t.matrix() << ct, -st, 0, j.a,  //
      st * ca, ct * ca, -sa, -sa * j.d,  //
      st * sa, ct * sa, ca, ca * j.d,  //
      0, 0, 0, 1;
  return t;
}

LinkFrames link_frames(const ArmModel& arm, const JointVector& q) {
  LinkFrames f;
  f[0] = Pose3::Identity();
  for (int i = 0; i < kArmJoints; ++i) f[i + 1] = f[i] * dh_transform(arm.joints[i], q[i]);
  return f;
}

Pose3 flange_pose(const ArmModel& arm, const JointVector& q) { return link_frames(arm, q)[kArmJoints]; }

Eigen::Matrix<double, 6, 6> jacobian(const ArmModel& arm, const JointVector& q) { return jacobian(link_frames(arm, q)); }

Eigen::Matrix<double, 6, 6> jacobian(const LinkFrames& f) {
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
