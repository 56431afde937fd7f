#include "boards/emulator/can_drives.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::emu {

using hal::canopen::NmtCommand;
using hal::canopen::NmtState;
using hal::canopen::PowerState;
namespace co = hal::canopen;

Status EmuCanDrives::attach(hal::MemoryCanEnd& bus, const hal::CanNodesDesc& nodes, int bus_index, EmuArm* arm,
                            EmuGripper* gripper, EmuWheels* wheels) {
  if (nodes.count > co::HeartbeatMonitor::kMaxNodes)
    return Error::make(Err::config, "emulator: %d CAN drives, at most %d", nodes.count, co::HeartbeatMonitor::kMaxNodes);
  bus_ = &bus;
  arm_ = arm;
  gripper_ = gripper;
  wheels_ = wheels;
  heartbeat_ms_ = nodes.heartbeat_ms;
  sync_period_us_ = nodes.sync_period_ms * 1000u;
  count_ = 0;
  for (int i = 0; i < nodes.count; ++i) {
    const hal::CanNodeDesc& d = nodes.nodes[i];
    if (d.bus != bus_index) continue;
    Node& n = nodes_[count_++];
    n = Node{};
    n.id = d.id;
    n.counts_per_unit = d.counts_per_unit;
    if (arm != nullptr && d.joint >= 0 && d.joint < kArmJoints) {
      n.kind = Kind::joint;
      n.joint = d.joint;
    } else if (gripper != nullptr && d.gripper) {
      n.kind = Kind::gripper;
    } else if (wheels != nullptr && d.wheel >= 0 && d.wheel < 2) {
      n.kind = Kind::wheel;
      n.wheel = d.wheel;
    }
    n.servo.max_torque = n.kind == Kind::gripper ? 1000 : kMaxTorquePermille;
  }
  MAGPIE_TRY(bus.subscribe(co::kNmtId, 0x7FF, &EmuCanDrives::on_nmt, this));
  MAGPIE_TRY(bus.subscribe(co::kSyncId, 0x7FF, &EmuCanDrives::on_sync, this));
  MAGPIE_TRY(bus.subscribe(co::kRpdo1Base, 0x780, &EmuCanDrives::on_rpdo1, this));
  MAGPIE_TRY(bus.subscribe(co::kRpdo2Base, 0x780, &EmuCanDrives::on_rpdo2, this));
  return bus.subscribe(co::kSdoRequestBase, 0x780, &EmuCanDrives::on_sdo, this);
}

EmuCanDrives::Node* EmuCanDrives::find(std::uint8_t id) {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == id) return &nodes_[i];
  return nullptr;
}

const EmuCanDrives::Servo* EmuCanDrives::servo_of(int node) const {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == node && nodes_[i].kind != Kind::beat_only) return &nodes_[i].servo;
  return nullptr;
}

std::uint16_t EmuCanDrives::statusword_of(int node) const {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == node) return statusword(nodes_[i]);
  return 0;
}

std::uint16_t EmuCanDrives::statusword(const Node& n) const {
  std::uint16_t sw = 0;
  switch (n.servo.state) {
    case PowerState::not_ready: sw = 0x0000; break;
    case PowerState::switch_on_disabled: sw = 0x0040; break;
    case PowerState::ready_to_switch_on: sw = 0x0031; break;
    case PowerState::switched_on: sw = 0x0033; break;
    case PowerState::operation_enabled: sw = 0x0037; break;
    case PowerState::quick_stop_active: sw = 0x0017; break;
    case PowerState::fault_reaction_active: sw = 0x001F; break;
    case PowerState::fault: sw = 0x0018; break;
  }
  sw |= co::kStatusRemote;
  if (n.servo.state == PowerState::operation_enabled && n.servo.mode == co::kModeCsp) sw |= co::kStatusFollowing;
  if (n.servo.following_error) sw |= co::kStatusFollowingError;
  if (n.kind == Kind::gripper) {
    const hal::GripperState g = gripper_->state();
    if (g.contact[0]) sw |= co::kStatusPadContact0;
    if (g.contact[1]) sw |= co::kStatusPadContact1;
  } else if (n.kind == Kind::wheel && wheels_->odometry().bumper) {
    sw |= co::kStatusBumper;
  }
  return sw;
}

// ---- the motors behind the drives ------------------------------------------------------------
double EmuCanDrives::motor_position(const Node& n) const {
  switch (n.kind) {
    case Kind::joint: return arm_->state().q[n.joint];
    case Kind::gripper: return gripper_->state().width;
    case Kind::wheel: return wheels_->travel(n.wheel) / wheels_->model().wheel_radius;
    case Kind::beat_only: break;
  }
  return 0;
}

void EmuCanDrives::motor_target(Node& n, double target) {
  n.servo.prev_target = n.servo.target;
  n.servo.target = target;
  n.servo.target_us = now_us_;
  switch (n.kind) {
    case Kind::joint: arm_->set_servo_target(n.joint, target); break;
    case Kind::gripper: {
      // Position within the jaws' travel, squeezing at the force limit 0x6072.
      const GripperModel& m = gripper_->model();
      const double force = std::min(n.servo.max_torque * 1e-6 * kGripperRatedForceMn, m.max_force);
      (void)gripper_->command(std::clamp(target, 0.0, m.max_opening), force);
      break;
    }
    case Kind::wheel: break;  // the position loop in step() drives the wheel toward it
    case Kind::beat_only: break;
  }
}

bool EmuCanDrives::following_error(const Node& n) const {
  switch (n.kind) {
    case Kind::joint: return std::abs(arm_->servo_target(n.joint) - arm_->state().q[n.joint]) > kFollowingWindow;
    case Kind::gripper: return false;  // the jaws stop on what they hold: the force limit, not a fault
    case Kind::wheel: return std::abs(n.servo.target - motor_position(n)) > kWheelFollowingWindow;
    case Kind::beat_only: break;
  }
  return false;
}

std::uint32_t EmuCanDrives::rated_torque(const Node& n) const {
  switch (n.kind) {
    case Kind::joint: return kRatedTorqueMnm[n.joint];
    case Kind::gripper: return kGripperRatedForceMn;
    case Kind::wheel: return kWheelRatedTorqueMnm;
    case Kind::beat_only: break;
  }
  return 0;
}

bool EmuCanDrives::faulty(const Node& n) const {
  return fault_node_ == n.id || (n.kind == Kind::joint && arm_->state().fault);
}

// Brakes on: the motor's set-point is where it is (the gripper's self-locking jaws keep their grip).
void EmuCanDrives::hold(Node& n) {
  switch (n.kind) {
    case Kind::joint: arm_->set_servo_target(n.joint, arm_->state().q[n.joint]); break;
    case Kind::wheel: n.servo.target = n.servo.prev_target = motor_position(n); break;
    case Kind::gripper:
    case Kind::beat_only: break;
  }
}

double EmuCanDrives::wheel_speed(const Node& n) const {
  if (n.servo.state != PowerState::operation_enabled) return 0;  // braked
  const double T = sync_period_us_ * 1e-6;
  const double ff = (n.servo.target - n.servo.prev_target) / T;
  const double since = std::min(static_cast<double>(now_us_ - n.servo.target_us) * 1e-6, T);
  const double e = n.servo.prev_target + ff * since - motor_position(n);  // against the line
  const double brake = wheels_->model().max_accel / wheels_->model().wheel_radius;  // [rad/s^2]
  const double fix = std::min(std::abs(e) / (2 * T), std::sqrt(2 * brake * std::abs(e)));
  return ff + (e < 0 ? -fix : fix);
}

void EmuCanDrives::enter_fault(Node& n, std::uint16_t emcy) {
  n.servo.state = PowerState::fault_reaction_active;  // passes to Fault at the next step
  hold(n);
  (void)bus_->send(co::emcy_frame(co::Emcy{n.id, emcy, 0x21}));  // generic + device profile error
}

void EmuCanDrives::set_drive_fault(int node) {
  fault_node_ = node;
  if (Node* n = find(static_cast<std::uint8_t>(node)); n != nullptr && n->kind != Kind::beat_only && hears(*n) &&
                                                        n->servo.state != PowerState::fault)
    enter_fault(*n, co::kEmcyOverCurrent);
}

void EmuCanDrives::on_nmt(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  const auto req = co::parse_nmt(f);
  if (!req) return;
  for (int i = 0; i < self->count_; ++i) {
    Node& n = self->nodes_[i];
    if ((req->node != 0 && req->node != n.id) || !self->hears(n)) continue;
    switch (req->cs) {
      case NmtCommand::start: n.state = NmtState::operational; break;
      case NmtCommand::stop: n.state = NmtState::stopped; break;
      case NmtCommand::enter_pre_operational: n.state = NmtState::pre_operational; break;
      case NmtCommand::reset_node:
      case NmtCommand::reset_communication:
        n.state = NmtState::boot_up;
        n.booted = false;  // boots again: a boot-up message, then pre-operational
        n.servo = Servo{};
        n.servo.max_torque = n.kind == Kind::gripper ? 1000 : kMaxTorquePermille;
        if (n.kind != Kind::beat_only) self->hold(n);
        break;
    }
  }
}

void EmuCanDrives::on_sync(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  if (f.dlc != 0 || f.rtr || f.extended) return;
  for (int i = 0; i < self->count_; ++i) {
    Node& n = self->nodes_[i];
    if (n.kind == Kind::beat_only || !self->hears(n) || n.state != NmtState::operational) continue;
    ++n.servo.syncs;
    const double q = self->motor_position(n);
    Servo& s = n.servo;
    double v = n.kind == Kind::joint ? self->arm_->state().qd[n.joint] : 0.0;  // the first SYNC: the motor's own
    if (s.synced && self->now_us_ > s.sync_us) v = (q - s.sync_q) / ((self->now_us_ - s.sync_us) * 1e-6);
    s.synced = true;
    s.sync_q = q;
    s.sync_us = self->now_us_;
    const auto counts = [&](double x) { return static_cast<std::int32_t>(std::lround(x * n.counts_per_unit)); };
    (void)self->bus_->send(co::tpdo1_frame(co::StatusPdo{n.id, self->statusword(n), s.mode}));
    (void)self->bus_->send(co::tpdo2_frame(co::ActualPdo{n.id, counts(q), counts(v)}));
    if (s.tpdo3) {
      (void)self->bus_->send(co::tpdo3_frame(co::TorquePdo{n.id, self->torque_of(n)}));
      ++s.tpdo3s;
    }
  }
}

// The servo drive a PDO is for, if it takes PDOs now (operational and heard), or nullptr.
EmuCanDrives::Node* EmuCanDrives::pdo_target(std::uint8_t id) {
  Node* n = find(id);
  if (n == nullptr || n->kind == Kind::beat_only || !hears(*n) || n->state != NmtState::operational) return nullptr;
  return n;
}

void EmuCanDrives::on_rpdo1(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  const auto p = co::parse_rpdo1(f);
  if (!p) return;  // a drive drops a PDO of the wrong length
  Node* n = self->pdo_target(p->node);
  if (n == nullptr) return;
  ++n->servo.rpdos;
  // Only cyclic synchronous position is offered: any other mode is not taken, and the display
  // keeps showing the mode the drive is in.
  if (p->mode == co::kModeCsp) n->servo.mode = co::kModeCsp;
  const PowerState before = n->servo.state;
  PowerState next = co::apply_controlword(before, p->controlword, n->servo.controlword);
  n->servo.controlword = p->controlword;
  // A fault reset is refused while the cause stays (an injected drive fault).
  if (before == PowerState::fault && next != PowerState::fault) {
    if (self->faulty(*n)) {
      next = PowerState::fault;
    } else {
      n->servo.following_error = false;
      (void)self->bus_->send(co::emcy_frame(co::Emcy{n->id, co::kEmcyNoError, 0}));  // error reset
    }
  }
  if (next == PowerState::operation_enabled && n->servo.mode != co::kModeCsp) next = before;  // no mode: refuse
  n->servo.state = next;
  if (next != PowerState::operation_enabled) self->hold(*n);
}

void EmuCanDrives::on_rpdo2(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  const auto p = co::parse_rpdo2(f);
  if (!p) return;  // wrong length: dropped
  Node* n = self->pdo_target(p->node);
  if (n == nullptr) return;
  ++n->servo.rpdos;
  // In Operation enabled the target is the motor's set-point; otherwise the brakes hold.
  if (n->servo.state == PowerState::operation_enabled) self->motor_target(*n, p->target / n->counts_per_unit);
}

std::int16_t EmuCanDrives::torque_of(const Node& n) const {
  if (n.kind == Kind::beat_only) return 0;
  if (torque_fault_node_ == n.id) return 32767;
  if (n.kind == Kind::wheel) return 0;  // no torque actual offered in TPDO3 by the wheels
  if (n.kind == Kind::gripper) {  // the squeeze per mille of rated, within the force limit
    const double pm = gripper_->state().force[0] * 1e6 / kGripperRatedForceMn;
    return static_cast<std::int16_t>(std::lround(std::clamp(pm, 0.0, static_cast<double>(n.servo.max_torque))));
  }
  // Per thousand of the rated torque, rounded as the drive's current reading is; its range is
  // the drive's max torque (a reading beyond it saturates).
  const double permille = arm_->state().tau[n.joint] * 1e6 / kRatedTorqueMnm[n.joint];
  const double lim = kMaxTorquePermille;
  return static_cast<std::int16_t>(std::lround(std::clamp(permille, -lim, lim)));
}

std::int16_t EmuCanDrives::torque_actual(int node) const {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == node) return torque_of(nodes_[i]);
  return 0;
}

void EmuCanDrives::sdo_upload(Node& n, const co::SdoRead& r, co::SdoReply& out) const {
  out.upload = true;
  const auto give = [&](std::uint32_t v, std::uint8_t size) {
    out.value = v;
    out.size = size;
  };
  const bool sub0 = r.subindex == 0;
  switch (r.index) {
    case co::kObjRatedTorque: give(rated_torque(n), 4); break;
    case co::kObjMaxTorque: give(n.servo.max_torque, 2); break;
    case co::kObjTorqueActual: give(static_cast<std::uint16_t>(torque_of(n)), 2); break;
    case co::kObjModeOfOperation:
    case co::kObjModeDisplay: give(static_cast<std::uint8_t>(n.servo.mode), 1); break;
    case co::kObjTpdo3Comm:
      if (r.subindex != 1) break;
      give((co::kTpdo3Base + n.id) | (n.servo.tpdo3 ? 0 : co::kPdoInvalid), 4);
      return;
    default:
      out.abort = true;
      out.abort_code = co::kAbortNoObject;
      return;
  }
  if (!sub0 || out.size == 0) {
    out.abort = true;
    out.abort_code = co::kAbortSubindex;
  }
}

void EmuCanDrives::sdo_download(Node& n, const co::SdoWrite& w, co::SdoReply& out) {
  out.abort = true;
  switch (w.index) {
    case co::kObjModeOfOperation:
      if (w.subindex != 0) {
        out.abort_code = co::kAbortSubindex;
      } else if (w.value != static_cast<std::uint32_t>(co::kModeCsp)) {
        out.abort_code = co::kAbortValueRange;  // only cyclic synchronous position is offered
      } else {
        n.servo.mode = co::kModeCsp;
        out.abort = false;
      }
      return;
    case co::kObjTpdo3Comm:
      // Only made valid or not: its COB-ID stays the predefined one.
      if (w.subindex != 1) {
        out.abort_code = co::kAbortSubindex;
      } else if ((w.value & ~co::kPdoInvalid) != co::kTpdo3Base + n.id) {
        out.abort_code = co::kAbortValueRange;
      } else {
        n.servo.tpdo3 = (w.value & co::kPdoInvalid) == 0;
        out.abort = false;
      }
      return;
    case co::kObjMaxTorque:
      // The gripper's force limit is written (0..100 % of rated); the others' is fixed.
      if (n.kind != Kind::gripper) {
        out.abort_code = co::kAbortReadOnly;
      } else if (w.subindex != 0) {
        out.abort_code = co::kAbortSubindex;
      } else if (w.size != 2 || w.value > 1000) {
        out.abort_code = co::kAbortValueRange;
      } else {
        n.servo.max_torque = static_cast<std::uint16_t>(w.value);
        if (n.servo.state == PowerState::operation_enabled) motor_target(n, n.servo.target);  // the squeeze at once
        out.abort = false;
      }
      return;
    case co::kObjRatedTorque:
    case co::kObjTorqueActual:
    case co::kObjModeDisplay: out.abort_code = co::kAbortReadOnly; return;
    default: out.abort_code = co::kAbortNoObject; return;
  }
}

void EmuCanDrives::on_sdo(void* ctx, const hal::CanFrame& f) {
  auto* self = static_cast<EmuCanDrives*>(ctx);
  const std::uint8_t id = static_cast<std::uint8_t>(f.id - co::kSdoRequestBase);
  Node* n = self->find(id);
  if (n == nullptr || n->kind == Kind::beat_only || !self->hears(*n) || n->state == NmtState::stopped) return;
  co::SdoReply r{id, static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8)), f.data[3], false, 0};
  if (self->sdo_abort_node_ == id) {  // injected: the server refuses everything
    r.abort = true;
    r.abort_code = co::kAbortDeviceState;
  } else if (const auto w = co::parse_sdo_write(f)) {
    self->sdo_download(*n, *w, r);
  } else if (const auto u = co::parse_sdo_read(f)) {
    self->sdo_upload(*n, *u, r);
  } else {
    r.abort = true;
    r.abort_code = co::kAbortCommand;
  }
  if (r.abort) ++n->servo.sdo_aborts;
  (void)self->bus_->send(co::sdo_reply_frame(r));
}

void EmuCanDrives::step(std::uint64_t now_us) {
  if (bus_ == nullptr) return;
  now_us_ = now_us;
  // The servo drives first: faults found since the last step, automatic transitions.
  for (int i = 0; i < count_; ++i) {
    Node& n = nodes_[i];
    if (n.kind == Kind::beat_only || !hears(n)) continue;
    Servo& s = n.servo;
    if (s.state == PowerState::not_ready) s.state = PowerState::switch_on_disabled;  // self-test done
    if (s.state == PowerState::fault_reaction_active) s.state = PowerState::fault;
    if (s.state == PowerState::quick_stop_active) hold(n);
    if (faulty(n) && s.state != PowerState::fault && s.state != PowerState::fault_reaction_active) {
      enter_fault(n, co::kEmcyOverCurrent);
    } else if (s.state == PowerState::operation_enabled && following_error(n)) {
      s.following_error = true;
      enter_fault(n, co::kEmcyFollowingError);
    }
  }
  bus_->run(0, 32);  // NMT, SDO, RPDOs and SYNC from the firmware
  // The wheels' position loops (braked out of Operation enabled). A silent drive goes on with
  // what it was last told.
  for (int i = 0; i < count_; ++i) {
    Node& n = nodes_[i];
    if (n.kind != Kind::wheel) continue;
    wheels_->set_servo_wheel(n.wheel, wheel_speed(n));
  }
  for (int i = 0; i < count_; ++i) {
    Node& n = nodes_[i];
    if (!hears(n)) continue;
    if (!n.booted) {
      (void)bus_->send(co::heartbeat_frame(n.id, NmtState::boot_up));
      n.booted = true;
      n.state = NmtState::pre_operational;
      n.next_beat_us = now_us + heartbeat_ms_ * 1000ull;
      continue;
    }
    if (now_us >= n.next_beat_us) {
      (void)bus_->send(co::heartbeat_frame(n.id, n.state));
      n.next_beat_us += heartbeat_ms_ * 1000ull;
      if (n.next_beat_us <= now_us) n.next_beat_us = now_us + heartbeat_ms_ * 1000ull;
    }
  }
  bus_->run(32, 0);
}

NmtState EmuCanDrives::state_of(int node) const {
  for (int i = 0; i < count_; ++i)
    if (nodes_[i].id == node) return nodes_[i].state;
  return NmtState::stopped;
}

}  // namespace magpie::emu
