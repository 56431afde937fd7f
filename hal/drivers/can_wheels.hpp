// The base's wheels over their CiA 402 drives on CAN (hal::Wheels): the firmware ramps the
// commanded speed and yaw rate within the base's acceleration (hal::BaseRamp, the same the
// emulated base follows), turns them into each wheel's angle and streams those as cyclic
// synchronous position set-points from the task that runs the base bus. The odometry is
// integrated from the drives' position actual values (TPDO2, sampled on SYNC), its speeds from
// their velocity actual. The bumper is a switch wired to both wheel drives, reported in their
// statusword's manufacturer-specific bit 14: as it is pressed, the command drops to zero and the
// set-points hold where the wheels are (no following error against an obstacle); the odometry's
// bumper stays raised until a new motion command. A wheel drive in fault, failed or silent makes set_velocity refuse with its reason.
#pragma once
#include "hal/drivers/cia402_master.hpp"
#include "hal/wheels.hpp"

namespace magpie::hal {

class CanWheels : public Wheels {
 public:
  explicit CanWheels(const BaseModel& m) : model_(m) {}
  // Drives `left` and `right` of `master` turn the wheels (attached by the caller).
  Status attach(canopen::Cia402Master& master, int left, int right);
  bool attached() const { return master_ != nullptr; }
  // The odometry's origin (where the base stands at start).
  void reset(const Pose2& p);

  const BaseModel& model() const override { return model_; }
  Status set_velocity(double v, double w) override;
  Odometry odometry() const override { return odo_; }

 private:
  static void on_cycle(void* ctx, std::uint64_t now_us);
  void cycle();
  int faulted() const;  // the wheel (0, 1) whose drive is faulted, failed or silent, or -1

  BaseModel model_;
  canopen::Cia402Master* master_ = nullptr;
  int drive_[2] = {0, 1};
  Odometry odo_;
  BaseRamp ramp_;
  double cmd_v_ = 0, cmd_w_ = 0;
  double setpoint_[2] = {0, 0};  // wheel angles [rad]
  double last_[2] = {0, 0};      // position actual at the last cycle [rad]
  bool have_last_ = false;
  bool switch_was_ = false;  // the bumper switch at the last cycle
  double cycle_s_ = 0.01;
};

}  // namespace magpie::hal
