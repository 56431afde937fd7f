// Forward kinematics and the geometric Jacobian of a modified-DH arm.
#pragma once
#include "algo/core/geometry.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::kin {

// Transform of link i (i = 1..6) in the arm base frame; frames[0] is identity.
using LinkFrames = std::array<Pose3, kArmJoints + 1>;

Pose3 dh_transform(const DhJoint& j, double q);
LinkFrames link_frames(const ArmModel& arm, const JointVector& q);
Pose3 flange_pose(const ArmModel& arm, const JointVector& q);  // in the arm base frame

// 6x6 geometric Jacobian of the flange (rows: linear velocity, angular velocity) in base frame.
Eigen::Matrix<double, 6, 6> jacobian(const ArmModel& arm, const JointVector& q);
// The same from frames already computed (callers that need both the pose and J).
Eigen::Matrix<double, 6, 6> jacobian(const LinkFrames& f);

// Yoshikawa manipulability sqrt(det(J J^T)).
double manipulability(const ArmModel& arm, const JointVector& q);

bool within_limits(const ArmModel& arm, const JointVector& q);

}  // namespace magpie::kin
