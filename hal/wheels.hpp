#pragma once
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

}  // namespace magpie::hal
