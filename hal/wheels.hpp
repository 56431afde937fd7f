#pragma once
#include <cmath>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::hal {

struct Odometry {
  Pose2 pose;          // integrated from wheel encoders (drifts)
  double v = 0;        // forward speed [m/s]
  double w = 0;        // yaw rate [rad/s]
  double distance = 0; // path length travelled [m]
  bool bumper = false; // contact with a wall or obstacle stopped the base
};

class Wheels {
 public:
  virtual ~Wheels() = default;
  virtual const BaseModel& model() const = 0;
  // Differential-drive velocity command, limited by the board's speed/acceleration.
  virtual Status set_velocity(double v, double w) = 0;
  virtual Odometry odometry() const = 0;
};

// Err::out_of_range if (v, w) is over the base's limits (each wheel's too: v +- w*track/2).
inline Status check_base_velocity(const BaseModel& m, double v, double w) {
  if (!std::isfinite(v) || !std::isfinite(w) || std::abs(v) > m.max_speed || std::abs(w) > m.max_yaw_rate)
    return Error::make(Err::out_of_range, "base velocity (%.3f m/s, %.3f rad/s) over limits (%.2f, %.2f)", v, w,
                       m.max_speed, m.max_yaw_rate);
  const double wheel = std::abs(v) + std::abs(w) * 0.5 * m.track;
  if (wheel > m.max_speed * 1.5) return Error::make(Err::out_of_range, "wheel speed %.3f m/s over limit", wheel);
  return {};
}

// The base's speed and yaw rate brought toward a command within its acceleration over dt
// (the yaw rate's limit is the wheels' acceleration over half the track).
struct BaseRamp {
  double v = 0, w = 0;
  void step(const BaseModel& m, double cmd_v, double cmd_w, double dt) {
    auto approach = [dt](double cur, double cmd, double amax) {
      const double dv = cmd - cur, lim = amax * dt;
      return cur + (dv > lim ? lim : (dv < -lim ? -lim : dv));
    };
    v = approach(v, cmd_v, m.max_accel);
    w = approach(w, cmd_w, m.max_accel / (0.5 * m.track));
  }
};

// Differential-drive odometry: each wheel's travel dl, dr [m] over dt moves the pose.
inline void integrate_wheel_travel(Odometry& o, double dl, double dr, double track, double dt) {
  const double ds = 0.5 * (dl + dr), dth = (dr - dl) / track;
  o.pose.x += ds * std::cos(o.pose.yaw + 0.5 * dth);
  o.pose.y += ds * std::sin(o.pose.yaw + 0.5 * dth);
  o.pose.yaw += dth;
  if (dt > 0) {
    o.v = ds / dt;
    o.w = dth / dt;
  }
  o.distance += std::abs(ds);
}

}  // namespace magpie::hal
