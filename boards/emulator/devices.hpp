// Emulated devices stepping on simulated time. Each one is first-order and deterministic for
// a given seed; the world (object, renderer, contact physics) plugs in through EmulatorBoard.
#pragma once
#include <cstdint>
#include <random>

#include "algo/core/joint_line.hpp"
#include "hal/arm.hpp"
#include "hal/camera.hpp"
#include "hal/clock.hpp"
#include "hal/gripper.hpp"
#include "hal/wheels.hpp"

namespace magpie::emu {

// What the emulator's stopwatch (task times, job slices) reads. `counted` makes a run
// reproducible: every reading advances it by kCountedReadUs, so a job's slice does the same work
// whatever the host's speed, and with it everything that follows on the simulated timeline
// (when the model is done, the odometry noise drawn meanwhile, the grasp chosen). `wall` measures
// the host's real compute time (benchmarks, lateness figures) at the price of run-to-run drift.
// `thread` reads the calling thread's CPU time: the firmware's own compute, without the time a
// shared host's other processes take from it (benchmarks on a loaded machine).
enum class Stopwatch : std::uint8_t { counted, wall, thread };
inline constexpr std::uint64_t kCountedReadUs = 1;  // below every task budget: no false overruns

class SimClock : public hal::Clock {
 public:
  using StepFn = void (*)(void* ctx, std::uint64_t now_us, double dt_s);
  void set_stepper(StepFn fn, void* ctx) { step_ = fn; ctx_ = ctx; }
  void set_realtime(bool on);
  void set_stopwatch(Stopwatch mode) { stopwatch_ = mode; }
  Stopwatch stopwatch() const { return stopwatch_; }
  std::uint64_t now_us() const override { return now_us_; }
  void sleep_until_us(std::uint64_t t_us) override;
  std::uint64_t stopwatch_us() const override;

 private:
  std::uint64_t now_us_ = 0;
  StepFn step_ = nullptr;
  void* ctx_ = nullptr;
  bool realtime_ = false;
  std::uint64_t wall_origin_us_ = 0;
  Stopwatch stopwatch_ = Stopwatch::counted;
  mutable std::uint64_t counted_us_ = 0;  // reading the counted stopwatch advances it
};

class EmuArm : public hal::Arm {
 public:
  explicit EmuArm(const ArmModel& m);
  const ArmModel& model() const override { return model_; }
  hal::ArmState state() const override { return st_; }
  Status set_target(const JointVector& q) override;
  void stop() override;
  void step(double dt);
  // Faults: a frozen joint stops following its target; a faulted drive refuses motion.
  void set_frozen_joint(int j) { frozen_ = j; }
  int frozen_joint() const { return frozen_; }
  void set_fault(bool f) { st_.fault = f; }
  void set_collision(bool c) { st_.collision = c; }
  void reset(const JointVector& q);
  // Servo mode: the joints are motors driven one by one (the CAN drives' cyclic set-points)
  // instead of along the arm's own line; each follows its set-point at up to kMotorHeadroom
  // times its speed limit, a frozen one not at all.
  static constexpr double kMotorHeadroom = 1.25;
  void set_servo_mode(bool on) { servo_ = on; }
  bool servo_mode() const { return servo_; }
  void set_servo_target(int j, double q) { servo_target_[j] = q; }
  double servo_target(int j) const { return servo_target_[j]; }
  // Joint torque sensing: the static holding torques the world computes for the arm's posture
  // and what it carries, plus each joint sensor's noise (kTorqueNoiseNm, one standard
  // deviation, drawn afresh every step from a seeded generator: the same run reads the same).
  static constexpr double kTorqueNoiseNm = 0.05;
  void seed_torque_noise(std::uint64_t seed) { torque_rng_.seed(seed); }
  void set_torque(const JointVector& holding);

 private:
  ArmModel model_;
  hal::ArmState st_;
  std::mt19937_64 torque_rng_{1};
  std::normal_distribution<double> torque_noise_{0.0, kTorqueNoiseNm};
  int frozen_ = -1;
  JointLine line_;  // the move in progress (algo/core/joint_line.hpp)
  bool servo_ = false;
  JointVector servo_target_{};
  void step_servo(double dt);
};

class EmuGripper : public hal::Gripper {
 public:
  explicit EmuGripper(const GripperModel& m);
  const GripperModel& model() const override { return model_; }
  hal::GripperState state() const override { return st_; }
  Status command(double width, double force) override;
  // Advances the jaws. The pads move together with the drive but each stops on its own where
  // it meets the object's true surface: `stop_minus` / `stop_plus` are those half-widths from
  // the hand centre, supplied by the world (< 0: nothing in that pad's way).
  void step(double dt, double stop_minus, double stop_plus);
  double pad_half(int i) const { return half_[i]; }
  double commanded_force() const { return force_; }

 private:
  GripperModel model_;
  hal::GripperState st_;
  double force_ = 0;
  double drive_ = 0;               // the drive's own opening (pads follow it until blocked)
  double half_[2] = {0, 0};        // each pad's face distance from the hand centre
};

class EmuWheels : public hal::Wheels {
 public:
  EmuWheels(const BaseModel& m, std::uint64_t seed);
  const BaseModel& model() const override { return model_; }
  Status set_velocity(double v, double w) override;
  hal::Odometry odometry() const override { return odo_; }
  // Integrates the true pose; `blocked(x, y)` says whether the footprint at x, y collides.
  template <class Blocked>
  void step(double dt, Blocked&& blocked);
  const Pose2& true_pose() const { return truth_; }
  void reset(const Pose2& p);
  void clear_bumper() { odo_.bumper = false; }
  // Servo mode (the wheels over their CAN drives): each wheel's speed [rad/s] is set by its
  // drive, and the bumper is a contact switch, pressed while the base pushes against something
  // (released once it moves again).
  void set_servo_mode(bool on) { servo_ = on; }
  void set_servo_wheel(int i, double rad_s);
  // Each wheel's travel as its encoder counts it [m] (0 left, 1 right; the same noise as the
  // odometry).
  double travel(int i) const { return travel_[i]; }

 private:
  void integrate_odometry(double v, double w, double dt);
  BaseModel model_;
  Pose2 truth_;
  hal::Odometry odo_;
  double cmd_v_ = 0, cmd_w_ = 0, v_ = 0, w_ = 0;
  bool servo_ = false;
  double servo_wheel_[2] = {0, 0};
  double travel_[2] = {0, 0};
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

template <class Blocked>
void EmuWheels::step(double dt, Blocked&& blocked) {
  hal::BaseRamp ramp{v_, w_};
  ramp.step(model_, cmd_v_, cmd_w_, dt);
  v_ = ramp.v;
  w_ = ramp.w;
  if (v_ == 0 && w_ == 0) return;
  Pose2 next = truth_;
  next.yaw += w_ * dt;
  next.x += v_ * dt * std::cos(truth_.yaw + 0.5 * w_ * dt);
  next.y += v_ * dt * std::sin(truth_.yaw + 0.5 * w_ * dt);
  if (blocked(next.x, next.y)) {
    v_ = w_ = cmd_v_ = cmd_w_ = 0;
    odo_.v = odo_.w = 0;
    odo_.bumper = true;
    return;
  }
  truth_ = next;
  if (servo_) odo_.bumper = false;
  integrate_odometry(v_, w_, dt);
}

// Until the world renders, the camera returns an honest blank frame and says so.
class EmuCamera : public hal::Camera {
 public:
  // `seq` is the frame's sequence number: the renderer seeds its noise with it, so a frame's
  // pixels never depend on when (in board time, which follows host load) it was taken.
  using RenderFn = bool (*)(void* ctx, std::uint8_t* rgb, std::uint32_t seq);
  EmuCamera(const CameraModel& m, std::uint8_t* buffer, const hal::Clock& clock);
  const CameraModel& model() const override { return model_; }
  Result<hal::Frame> capture() override;
  const char* status_text() const override { return status_; }
  void set_renderer(RenderFn fn, void* ctx) { render_ = fn; ctx_ = ctx; }
  // Faults: drop every n-th frame (0 = none); deliver black frames.
  void set_drop_every(std::uint32_t n) { drop_every_ = n; }
  void set_black(bool b) { black_ = b; }
  std::uint32_t drop_every() const { return drop_every_; }
  bool black() const { return black_; }

 private:
  CameraModel model_;
  std::uint8_t* buf_;
  const hal::Clock& clock_;
  RenderFn render_ = nullptr;
  void* ctx_ = nullptr;
  std::uint32_t seq_ = 0, drop_every_ = 0;
  bool black_ = false;
  const char* status_ = "blank (no renderer)";
};

}  // namespace magpie::emu
