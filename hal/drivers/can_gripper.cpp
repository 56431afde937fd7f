#include "hal/drivers/can_gripper.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::hal {

namespace co = canopen;

Status CanGripper::attach(co::Cia402Master& master, int index) {
  if (index < 0 || index >= master.count()) return Error::make(Err::config, "can gripper: drive %d not attached", index);
  master_ = &master;
  index_ = index;
  cycle_s_ = master.timing().cycle_us * 1e-6;
  target_ = setpoint_ = model_.max_opening;
  return master.add_client(&CanGripper::on_cycle, this);
}

double CanGripper::actual() const { return master_->position(index_); }

std::uint16_t CanGripper::force_limit_permille() const {
  const auto& d = master_->drive(index_);
  if (d.rated_torque_mnm == 0) return 0;
  const double pm = std::round(force_ * 1e6 / d.rated_torque_mnm);
  return static_cast<std::uint16_t>(std::clamp(pm, 0.0, 32767.0));
}

GripperState CanGripper::state() const {
  GripperState s;
  const auto& d = master_->drive(index_);
  s.width = actual();
  s.target_width = target_;
  double f = 0;
  if (master_->torque(index_, f)) s.force[0] = s.force[1] = std::max(f, 0.0);  // force actual, both pads
  s.contact[0] = d.pdo_heard() && (d.statusword & co::kStatusPadContact0) != 0;
  s.contact[1] = d.pdo_heard() && (d.statusword & co::kStatusPadContact1) != 0;
  s.fault = master_->first_fault() >= 0 && (d.phase == co::Cia402Master::Phase::faulted ||
                                            d.phase == co::Cia402Master::Phase::failed || d.silent);
  const bool both = s.contact[0] && s.contact[1];
  const bool moving = !ready_ || restart_ || setpoint_ != target_ || std::abs(target_ - s.width) > kInPosition;
  s.moving = moving && !both && !s.fault;
  return s;
}

Status CanGripper::command(double width, double force) {
  if (!std::isfinite(width) || width < 0 || width > model_.max_opening)
    return Error::make(Err::out_of_range, "gripper width %.4f outside [0, %.3f] m", width, model_.max_opening);
  if (!std::isfinite(force) || force < 0 || force > model_.max_force)
    return Error::make(Err::out_of_range, "gripper force %.1f outside [0, %.0f] N", force, model_.max_force);
  const auto& d = master_->drive(index_);
  if (d.phase == co::Cia402Master::Phase::faulted || d.phase == co::Cia402Master::Phase::failed)
    return Error::make(Err::hardware, "gripper refused: %s", d.error.code != Err::ok ? d.error.text : "drive faulted");
  target_ = width;
  force_ = force;
  restart_ = true;
  return {};
}

void CanGripper::on_cycle(void* ctx, std::uint64_t) { static_cast<CanGripper*>(ctx)->cycle(); }

void CanGripper::cycle() {
  const double q = actual();
  // The force actual flows all the time (the squeeze is judged by it), the limit follows the command.
  master_->want_torque(index_, true);
  const auto& d = master_->drive(index_);
  if (d.rated_torque_mnm != 0) master_->set_max_torque(index_, force_limit_permille());
  ready_ = false;
  if (d.phase != co::Cia402Master::Phase::enabled) {  // the jaws stay where they are until it is enabled
    setpoint_ = q;
    return;
  }
  // A new force limit not yet confirmed: the line waits where it is (a squeeze goes on at the
  // limit the drive has, it does not let go meanwhile).
  if (!d.max_torque_set()) {
    master_->set_target(index_, std::clamp(setpoint_, 0.0, model_.max_opening));
    return;
  }
  ready_ = true;
  if (restart_) {
    // Opening starts from where the jaws are (not from a squeeze's set-point below them);
    // closing goes on from the set-point if it is below them already (squeezing: a jump up to
    // the pads' width would let one go).
    setpoint_ = target_ >= q ? std::max(setpoint_, q) : std::min(setpoint_, q);
    restart_ = false;
  }
  const double step = model_.speed * cycle_s_;
  setpoint_ += std::clamp(target_ - setpoint_, -step, step);
  if (std::abs(target_ - setpoint_) < 1e-9) setpoint_ = target_;
  master_->set_target(index_, std::clamp(setpoint_, 0.0, model_.max_opening));
}

}  // namespace magpie::hal
