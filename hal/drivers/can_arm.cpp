#include "hal/drivers/can_arm.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::hal {

Status CanArm::attach(CanBus& bus, const CanNodesDesc& nodes, std::uint64_t now_us) {
  canopen::Cia402DriveDesc drives[kArmJoints] = {};
  int found = 0;
  for (int i = 0; i < nodes.count; ++i) {
    const CanNodeDesc& n = nodes.nodes[i];
    if (n.joint < 0) continue;
    if (n.joint >= kArmJoints || drives[n.joint].node != 0)
      return Error::make(Err::config, "can arm: node %d (%s) drives joint %d twice or out of 1..%d", n.id, n.name,
                         n.joint + 1, kArmJoints);
    drives[n.joint] = canopen::Cia402DriveDesc{n.id, n.name, n.counts_per_unit};
    ++found;
  }
  if (found != kArmJoints) return Error::make(Err::config, "can arm: %d joint drives listed, need %d", found, kArmJoints);
  if (nodes.sync_period_ms == 0) return Error::make(Err::config, "can arm: SYNC period 0 ms");
  canopen::Cia402Timing t;
  t.cycle_us = nodes.sync_period_ms * 1000u;
  cycle_s_ = nodes.sync_period_ms * 1e-3;
  MAGPIE_TRY(master_.attach(bus, drives, kArmJoints, t, now_us));
  return master_.add_client(&CanArm::on_cycle, this);
}

JointVector CanArm::actual() const {
  JointVector q;
  for (int j = 0; j < kArmJoints; ++j) q[j] = master_.position(j);
  return q;
}

ArmState CanArm::state() const {
  ArmState s;
  s.q = actual();
  for (int j = 0; j < kArmJoints; ++j) s.qd[j] = master_.velocity(j);  // the drives' velocity actual
  s.target = target_;
  // Joint torque: the drives' torque actual (TPDO3 while the arm stands still), all six good
  // and fresh or none (a static torque from a moving arm, or five of six, weighs nothing).
  JointVector tau{};
  bool torque = true;
  for (int j = 0; j < kArmJoints && torque; ++j) torque = master_.torque(j, tau[j]);
  if (torque) s.tau = tau;
  s.has_torque = torque;
  s.fault = master_.first_fault() >= 0;
  bool moving = !ready_ || pending_ || !line_.done();
  for (int j = 0; j < kArmJoints && !moving; ++j) moving = std::abs(target_[j] - s.q[j]) > kInPosition;
  s.moving = moving && !s.fault;
  return s;
}

Status CanArm::set_target(const JointVector& q) {
  if (const int f = master_.first_fault(); f >= 0) {
    const auto& d = master_.drive(f);
    return Error::make(Err::hardware, "arm refused: %s", d.error.code != Err::ok ? d.error.text : "drive faulted");
  }
  MAGPIE_TRY(check_joint_target(model_, q));
  target_ = q;
  if (!ready_) {  // the line starts once every drive is enabled
    pending_ = true;
    return {};
  }
  JointVector v;
  for (int j = 0; j < kArmJoints; ++j) v[j] = line_.velocity(j);
  line_.start(model_, setpoint_, v, q);
  return {};
}

void CanArm::stop() {
  const JointVector q = actual();
  line_.hold(q);
  setpoint_ = target_ = q;
  pending_ = false;
  for (int j = 0; j < kArmJoints; ++j) master_.set_target(j, q[j]);
}

void CanArm::on_cycle(void* ctx, std::uint64_t) { static_cast<CanArm*>(ctx)->cycle(); }

void CanArm::cycle() {
  const JointVector q = actual();
  const bool was_ready = ready_;
  ready_ = master_.all_enabled();
  if (!ready_) {  // the drives hold where they are until every one is enabled
    master_.want_torque(false);
    line_.hold(q);
    setpoint_ = q;
    if (!pending_) target_ = q;
    return;
  }
  if (!was_ready && !pending_) target_ = q;
  if (pending_) {
    line_.start(model_, setpoint_, JointVector{}, target_);
    pending_ = false;
  }
  line_.step(cycle_s_);
  for (int j = 0; j < kArmJoints; ++j) {
    setpoint_[j] = std::clamp(line_.position(j), model_.joints[j].lo, model_.joints[j].hi);
    master_.set_target(j, setpoint_[j]);
  }
  // Torque actual from the drives once the set-points stand still (what the arm's torques are
  // read for: its holding torques); off while it moves, which saves the bus 6 TPDO3s a cycle.
  master_.want_torque(line_.done());
}

}  // namespace magpie::hal
