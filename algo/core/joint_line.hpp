// The arm's synchronous point-to-point move, the hal::Arm contract: the joints go together along
// the straight line in joint space, q = from + s (to - from), s one trapezoid in time from 0 to 1
// whose speed and acceleration limits are the tightest of the joints' for their share of the line.
// The emulator's arm follows it; a drive-bus arm streams it to its servo drives as set-points.
#pragma once
#include "algo/core/robot_model.hpp"

namespace magpie {

class JointLine {
 public:
  // At rest at q.
  void hold(const JointVector& q);
  // A new line from q to `to`, keeping what of the velocity qd lies along it.
  void start(const ArmModel& m, const JointVector& q, const JointVector& qd, const JointVector& to);
  // Advances the trapezoid by dt [s]: the fastest speed from which the line can still stop at its end.
  void step(double dt);
  bool done() const { return s_ >= 1; }
  const JointVector& from() const { return from_; }
  const JointVector& to() const { return to_; }
  // Joint j's position and velocity on the line now.
  double position(int j) const { return from_[j] + s_ * (to_[j] - from_[j]); }
  double velocity(int j) const { return sd_ * (to_[j] - from_[j]); }

 private:
  JointVector from_{}, to_{};
  double s_ = 1, sd_ = 0;
  double s_vmax_ = 0, s_amax_ = 0;
};

}  // namespace magpie
