#pragma once
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::hal {

struct ArmState {
  JointVector q{};        // measured joint positions [rad]
  JointVector qd{};       // measured joint velocities [rad/s]
  JointVector target{};   // last accepted target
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

}  // namespace magpie::hal
