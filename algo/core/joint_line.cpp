#include "algo/core/joint_line.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie {

void JointLine::hold(const JointVector& q) {
  from_ = to_ = q;
  s_ = 1;
  sd_ = 0;
}

void JointLine::start(const ArmModel& m, const JointVector& q, const JointVector& qd, const JointVector& to) {
  double len2 = 0, along = 0;
  s_vmax_ = s_amax_ = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kArmJoints; ++i) {
    const double d = to[i] - q[i];
    len2 += d * d;
    along += qd[i] * d;
    if (std::abs(d) > 1e-12) {
      s_vmax_ = std::min(s_vmax_, m.joints[i].vmax / std::abs(d));
      s_amax_ = std::min(s_amax_, m.joints[i].amax / std::abs(d));
    }
  }
  from_ = q;
  to_ = to;
  s_ = len2 > 0 ? 0 : 1;
  sd_ = len2 > 0 ? std::clamp(along / len2, 0.0, s_vmax_) : 0;
}

void JointLine::step(double dt) {
  if (s_ >= 1) return;
  const double left = 1 - s_;
  const double v_des = std::min({s_vmax_, std::sqrt(2.0 * s_amax_ * left), left / dt});
  sd_ += std::clamp(v_des - sd_, -s_amax_ * dt, s_amax_ * dt);
  s_ += sd_ * dt;
  if (s_ >= 1) s_ = 1, sd_ = 0;
}

}  // namespace magpie
