#include "hal/drivers/can_wheels.hpp"

namespace magpie::hal {

namespace co = canopen;

Status CanWheels::attach(co::Cia402Master& master, int left, int right) {
  if (left < 0 || right < 0 || left >= master.count() || right >= master.count() || left == right)
    return Error::make(Err::config, "can wheels: drives %d and %d not attached", left, right);
  master_ = &master;
  drive_[0] = left;
  drive_[1] = right;
  cycle_s_ = master.timing().cycle_us * 1e-6;
  return master.add_client(&CanWheels::on_cycle, this);
}

void CanWheels::reset(const Pose2& p) {
  odo_ = Odometry{};
  odo_.pose = p;
  cmd_v_ = cmd_w_ = 0;
  ramp_ = BaseRamp{};
}

int CanWheels::faulted() const {
  for (int i = 0; i < 2; ++i) {
    const auto& d = master_->drive(drive_[i]);
    if (d.phase == co::Cia402Master::Phase::faulted || d.phase == co::Cia402Master::Phase::failed || d.silent) return i;
  }
  return -1;
}

Status CanWheels::set_velocity(double v, double w) {
  MAGPIE_TRY(check_base_velocity(model_, v, w));
  if (const int f = faulted(); f >= 0 && (v != 0 || w != 0)) {
    const auto& d = master_->drive(drive_[f]);
    return Error::make(Err::hardware, "base refused: %s", d.error.code != Err::ok ? d.error.text : "wheel drive faulted");
  }
  cmd_v_ = v;
  cmd_w_ = w;
  if (v != 0 || w != 0) odo_.bumper = false;
  return {};
}

void CanWheels::on_cycle(void* ctx, std::uint64_t) { static_cast<CanWheels*>(ctx)->cycle(); }

void CanWheels::cycle() {
  const double r = model_.wheel_radius, half = 0.5 * model_.track;
  double q[2], qd[2];
  bool bumper = false;
  for (int i = 0; i < 2; ++i) {
    q[i] = master_->position(drive_[i]);
    qd[i] = master_->velocity(drive_[i]);
    const auto& d = master_->drive(drive_[i]);
    bumper = bumper || (d.pdo_heard() && (d.statusword & co::kStatusBumper) != 0);
  }
  // Odometry from what the encoders counted since the last cycle.
  const bool heard = master_->drive(drive_[0]).actual_heard && master_->drive(drive_[1]).actual_heard;
  if (heard) {
    if (have_last_) integrate_wheel_travel(odo_, (q[0] - last_[0]) * r, (q[1] - last_[1]) * r, model_.track, 0);
    last_[0] = q[0];
    last_[1] = q[1];
    have_last_ = true;
    odo_.v = 0.5 * (qd[0] + qd[1]) * r;
    odo_.w = (qd[1] - qd[0]) * r / model_.track;
  }
  const bool pressed = bumper && !switch_was_;  // the switch's edge: backing off it stays possible
  switch_was_ = bumper;
  if (pressed) {  // stopped where it stands, until a new command
    odo_.bumper = true;
    cmd_v_ = cmd_w_ = 0;
    ramp_ = BaseRamp{};
    setpoint_[0] = q[0];
    setpoint_[1] = q[1];
  }
  const bool enabled = master_->drive(drive_[0]).phase == co::Cia402Master::Phase::enabled &&
                       master_->drive(drive_[1]).phase == co::Cia402Master::Phase::enabled;
  if (!enabled) {  // both hold where they are until both are enabled
    ramp_ = BaseRamp{};
    setpoint_[0] = q[0];
    setpoint_[1] = q[1];
    return;
  }
  ramp_.step(model_, cmd_v_, cmd_w_, cycle_s_);
  setpoint_[0] += (ramp_.v - ramp_.w * half) / r * cycle_s_;
  setpoint_[1] += (ramp_.v + ramp_.w * half) / r * cycle_s_;
  for (int i = 0; i < 2; ++i) master_->set_target(drive_[i], setpoint_[i]);
}

}  // namespace magpie::hal
