#include "boards/emulator/devices.hpp"

#include <algorithm>
#include <limits>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <thread>

#include "algo/kinematics/forward.hpp"

namespace magpie::emu {
namespace {
std::uint64_t wall_us() {
  using namespace std::chrono;
  return static_cast<std::uint64_t>(duration_cast<microseconds>(steady_clock::now().time_since_epoch()).count());
}
std::uint64_t thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}
}  // namespace

// ---- clock ---------------------------------------------------------------------------------
void SimClock::set_realtime(bool on) {
  realtime_ = on;
  wall_origin_us_ = wall_us() - now_us_;
}

void SimClock::sleep_until_us(std::uint64_t t_us) {
  if (t_us <= now_us_) return;
  if (realtime_) {
    const std::uint64_t wall_target = wall_origin_us_ + t_us;
    const std::uint64_t w = wall_us();
    if (wall_target > w) std::this_thread::sleep_for(std::chrono::microseconds(wall_target - w));
  }
  const double dt = static_cast<double>(t_us - now_us_) * 1e-6;
  now_us_ = t_us;
  if (step_) step_(ctx_, now_us_, dt);
}

std::uint64_t SimClock::stopwatch_us() const {
  if (stopwatch_ == Stopwatch::wall) return wall_us();
  if (stopwatch_ == Stopwatch::thread) return thread_cpu_us();
  counted_us_ += kCountedReadUs;
  return counted_us_;
}

// ---- arm -----------------------------------------------------------------------------------
EmuArm::EmuArm(const ArmModel& m) : model_(m) {}

void EmuArm::reset(const JointVector& q) {
  st_ = hal::ArmState{};
  st_.q = q;
  st_.target = q;
  line_.hold(q);
  servo_target_ = q;
}

Status EmuArm::set_target(const JointVector& q) {
  if (st_.fault) return Error::make(Err::hardware, "arm drive faulted");
  MAGPIE_TRY(hal::check_joint_target(model_, q));
  // A new line from where the arm is, keeping what of its speed lies along the new line.
  line_.start(model_, st_.q, st_.qd, q);
  st_.target = q;
  return {};
}

void EmuArm::stop() {
  line_.hold(st_.q);
  st_.target = st_.q;
  st_.qd = JointVector{};
  st_.moving = false;
}

void EmuArm::step(double dt) {
  if (st_.fault) {
    st_.qd = JointVector{};
    st_.moving = false;
    return;
  }
  if (servo_) {
    step_servo(dt);
    return;
  }
  line_.step(dt);
  bool moving = false;
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = model_.joints[i];
    if (i == frozen_) {  // a frozen joint stays where it is; the others go on along the line
      st_.qd[i] = 0;
    } else {
      st_.q[i] = std::clamp(line_.position(i), j.lo, j.hi);
      st_.qd[i] = line_.velocity(i);
    }
    if (std::abs(st_.target[i] - st_.q[i]) > 1e-6 || std::abs(st_.qd[i]) > 1e-6) moving = true;
  }
  st_.moving = moving;
}

void EmuArm::step_servo(double dt) {
  bool moving = false;
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = model_.joints[i];
    const double before = st_.q[i];
    if (i != frozen_) {
      const double lim = j.vmax * kMotorHeadroom * dt;
      st_.q[i] = std::clamp(before + std::clamp(servo_target_[i] - before, -lim, lim), j.lo, j.hi);
    }
    st_.qd[i] = (st_.q[i] - before) / dt;
    st_.target[i] = servo_target_[i];
    if (std::abs(st_.qd[i]) > 1e-6 || std::abs(servo_target_[i] - st_.q[i]) > 1e-6) moving = true;
  }
  st_.moving = moving;
}

void EmuArm::set_torque(const JointVector& holding) {
  for (int i = 0; i < kArmJoints; ++i) st_.tau[i] = holding[i] + torque_noise_(torque_rng_);
  st_.has_torque = true;
}

// ---- gripper -------------------------------------------------------------------------------
EmuGripper::EmuGripper(const GripperModel& m) : model_(m) {
  st_.width = st_.target_width = drive_ = m.max_opening;
  half_[0] = half_[1] = 0.5 * m.max_opening;
}

Status EmuGripper::command(double width, double force) {
  if (!std::isfinite(width) || width < 0 || width > model_.max_opening)
    return Error::make(Err::out_of_range, "gripper width %.4f outside [0, %.3f] m", width, model_.max_opening);
  if (!std::isfinite(force) || force < 0 || force > model_.max_force)
    return Error::make(Err::out_of_range, "gripper force %.1f outside [0, %.0f] N", force, model_.max_force);
  st_.target_width = width;
  force_ = force;
  return {};
}

void EmuGripper::step(double dt, double stop_minus, double stop_plus) {
  const double stops[2] = {stop_minus, stop_plus};
  const double step = model_.speed * dt;
  // The drive cannot close past the point where both pads are blocked.
  double floor_width = 0;
  if (stops[0] >= 0 && stops[1] >= 0) floor_width = 2.0 * std::min(stops[0], stops[1]);
  const double err = st_.target_width - drive_;
  drive_ = std::max(drive_ + std::clamp(err, -step, step), std::min(floor_width, drive_));
  bool both = true;
  for (int i = 0; i < 2; ++i) {
    const bool blocked = stops[i] >= 0 && 0.5 * drive_ <= stops[i];
    half_[i] = blocked ? stops[i] : 0.5 * drive_;
    st_.contact[i] = blocked;
    both = both && blocked;
  }
  st_.width = half_[0] + half_[1];
  // Squeeze only with both pads on and the drive still asked to close further.
  const double f = both && st_.target_width < st_.width - 1e-9 ? force_ : 0.0;
  st_.force[0] = st_.force[1] = f;
  st_.moving = !both && std::abs(st_.target_width - drive_) > 1e-6;
}

// ---- wheels --------------------------------------------------------------------------------
EmuWheels::EmuWheels(const BaseModel& m, std::uint64_t seed) : model_(m), rng_(seed) {}

void EmuWheels::reset(const Pose2& p) {
  truth_ = p;
  odo_ = hal::Odometry{};
  odo_.pose = p;
  cmd_v_ = cmd_w_ = v_ = w_ = 0;
  servo_wheel_[0] = servo_wheel_[1] = 0;
}

Status EmuWheels::set_velocity(double v, double w) {
  MAGPIE_TRY(hal::check_base_velocity(model_, v, w));
  cmd_v_ = v;
  cmd_w_ = w;
  if (v != 0 || w != 0) odo_.bumper = false;
  return {};
}

void EmuWheels::set_servo_wheel(int i, double rad_s) {
  servo_wheel_[i] = rad_s;
  // The drives' wheel speeds as the base's: within its limits (the drives' current limits).
  const double r = model_.wheel_radius, half = 0.5 * model_.track;
  const double vmax = 1.5 * model_.max_speed;
  const double wl = std::clamp(servo_wheel_[0] * r, -vmax, vmax), wr = std::clamp(servo_wheel_[1] * r, -vmax, vmax);
  cmd_v_ = 0.5 * (wl + wr);
  cmd_w_ = (wr - wl) / (2.0 * half);
}

void EmuWheels::integrate_odometry(double v, double w, double dt) {
  // Encoder noise: 0.5 % on each wheel's travel, independent per step.
  const double half = 0.5 * model_.track;
  const double dl = (v - w * half) * dt * (1.0 + 0.005 * noise_(rng_));
  const double dr = (v + w * half) * dt * (1.0 + 0.005 * noise_(rng_));
  travel_[0] += dl;
  travel_[1] += dr;
  hal::integrate_wheel_travel(odo_, dl, dr, model_.track, dt);
}

// ---- camera --------------------------------------------------------------------------------
EmuCamera::EmuCamera(const CameraModel& m, std::uint8_t* buffer, const hal::Clock& clock)
    : model_(m), buf_(buffer), clock_(clock) {}

Result<hal::Frame> EmuCamera::capture() {
  ++seq_;
  if (drop_every_ != 0 && seq_ % drop_every_ == 0) {
    status_ = "frame dropped (fault)";
    return Error::make(Err::hardware, "camera frame %u dropped", seq_);
  }
  const std::size_t n = static_cast<std::size_t>(model_.width) * model_.height * 3;
  bool rendered = false;
  if (black_) {
    std::memset(buf_, 0, n);
    status_ = "black frames (fault)";
  } else if (render_ && render_(ctx_, buf_, seq_)) {
    rendered = true;
    status_ = "rendering";
  } else {
    std::memset(buf_, 0, n);
    status_ = "blank (no renderer)";
  }
  hal::Frame f;
  f.rgb = buf_;
  f.width = model_.width;
  f.height = model_.height;
  f.stamp_us = clock_.now_us();
  f.seq = seq_;
  f.blank = !rendered;
  return f;
}

}  // namespace magpie::emu
