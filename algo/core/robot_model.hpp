// Geometric models of the robot that algorithms need: arm kinematics (modified DH),
// parallel-jaw gripper geometry, pinhole camera. Plain data; boards fill them in constexpr.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>

namespace magpie {

constexpr int kArmJoints = 6;
using JointVector = std::array<double, kArmJoints>;

// The largest joint's travel from a to b [rad], and the posture a fraction t along the
// straight line in joint space (the way hal::Arm moves).
inline double max_joint_travel(const JointVector& a, const JointVector& b) {
  double m = 0;
  for (int j = 0; j < kArmJoints; ++j) m = std::max(m, b[j] > a[j] ? b[j] - a[j] : a[j] - b[j]);
  return m;
}
inline JointVector joint_lerp(const JointVector& a, const JointVector& b, double t) {
  JointVector q;
  for (int j = 0; j < kArmJoints; ++j) q[j] = a[j] + (b[j] - a[j]) * t;
  return q;
}

// Modified (Craig) DH: T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i + offset) TransZ(d_i)
struct DhJoint {
  double alpha;         // alpha_{i-1} [rad]
  double a;             // a_{i-1} [m]
  double d;             // d_i [m]
  double theta_offset;  // [rad]
  double lo, hi;        // joint limits [rad]
  double vmax;          // [rad/s]
  double amax;          // [rad/s^2]
};

struct ArmModel {
  std::array<DhJoint, kArmJoints> joints;
  double mount_height;  // arm base above the floor [m]
  double mount_x;       // arm base ahead of the base centre [m]
  // Links 2..6 as capsules of this radius between successive DH frame origins: what the
  // planner keeps off the desk and the emulator collides [m].
  double link_radius = 0.04;
  // The arm's own weight as the joints carry it (algo/kinematics/payload.hpp): link i
  // (1..5) a point mass at the midpoint between the origins of DH frames i and i+1, link 6
  // at the flange, and the tool (the hand) at tool_com_z along the flange's z [kg, m].
  // Nominal values: what the joint torques of an arm holding nothing are predicted from.
  std::array<double, kArmJoints> link_mass{};
  double tool_mass = 0;
  double tool_com_z = 0;
};

// Parallel-jaw gripper, hand frame: x = closing axis, z = approach (palm -> fingertips).
struct GripperModel {
  double max_opening;       // [m]
  double pad_length;        // along z [m]
  double pad_width;         // along y [m]
  double finger_thickness;  // outside each pad along x [m]
  double finger_length;     // from tip back along -z [m]
  double palm[3];           // palm box size x, y, z [m]
  double flange_to_tip;     // flange origin to fingertip plane along approach [m]
  double max_force;         // per finger [N]
  double speed;             // closing speed [m/s]
};

struct CameraModel {
  int width, height;
  double fx, fy, cx, cy;
  // Camera mount on the flange: camera axes (x right, y down, z forward) in flange frame.
  double mount_xyz[3];  // [m]
  double mount_rpy[3];  // [rad], roll-pitch-yaw applied as Rz*Ry*Rx
};

struct BaseModel {
  double wheel_radius;  // [m]
  double track;         // wheel separation [m]
  double max_speed;     // [m/s]
  double max_accel;     // [m/s^2]
  double max_yaw_rate;  // [rad/s]
  double radius;        // footprint radius for collisions [m]
};

}  // namespace magpie
