#pragma once
#include <cmath>

#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::hal {

struct ArmState {
  JointVector q{};        // measured joint positions [rad]
  JointVector qd{};       // measured joint velocities [rad/s]
  JointVector target{};   // last accepted target
  // Measured joint torques [N m] (the motors' holding torque, positive about each joint's
  // axis; algo/kinematics/payload.hpp), valid only where the arm measures them.
  JointVector tau{};
  bool has_torque = false;
  bool moving = false;
  bool fault = false;     // a drive faulted or froze
  bool collision = false; // a link touches the desk or the object
};

class Arm {
 public:
  virtual ~Arm() = default;
  virtual const ArmModel& model() const = 0;
  virtual ArmState state() const = 0;
  // Joints move to the target within velocity and acceleration limits, together: the arm
  // goes along the straight line in joint space from where it is (synchronous point-to-point,
  // as arm controllers move), so a planner can check the path between two postures.
  // Err::out_of_range if outside the joint limits (state unchanged).
  virtual Status set_target(const JointVector& q) = 0;
  virtual void stop() = 0;  // hold the current position
};

// Err::out_of_range naming the first joint of q outside its limits (or not finite).
inline Status check_joint_target(const ArmModel& m, const JointVector& q) {
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = m.joints[i];
    if (!std::isfinite(q[i]) || q[i] < j.lo || q[i] > j.hi)
      return Error::make(Err::out_of_range, "joint %d target %.4f outside [%.4f, %.4f]", i + 1, q[i], j.lo, j.hi);
  }
  return {};
}

}  // namespace magpie::hal
