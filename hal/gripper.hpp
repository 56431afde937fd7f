#pragma once
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::hal {

struct GripperState {
  double width = 0;           // current opening [m]
  double target_width = 0;    // commanded opening [m]
  double force[2] = {0, 0};   // per pad [N]
  bool contact[2] = {false, false};
  bool moving = false;
  bool fault = false;
};

class Gripper {
 public:
  virtual ~Gripper() = default;
  virtual const GripperModel& model() const = 0;
  virtual GripperState state() const = 0;
  // Move to `width`, squeezing with at most `force` per finger once in contact.
  virtual Status command(double width, double force) = 0;
};

}  // namespace magpie::hal
