#include "hal/drivers/cia402_master.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace magpie::hal::canopen {

const char* Cia402Master::phase_name(Phase p) {
  switch (p) {
    case Phase::waiting: return "waiting";
    case Phase::set_mode: return "set_mode";
    case Phase::enabling: return "enabling";
    case Phase::enabled: return "enabled";
    case Phase::faulted: return "faulted";
    case Phase::failed: return "failed";
  }
  return "?";
}

Status Cia402Master::attach(CanBus& bus, const Cia402DriveDesc* drives, int count, const Cia402Timing& timing,
                            std::uint64_t now_us) {
  if (count > kMaxDrives) return Error::make(Err::config, "cia402: %d drives, at most %d", count, kMaxDrives);
  if (timing.cycle_us == 0 || timing.mode_timeout_us == 0 || timing.sdo_per_cycle < 1)
    return Error::make(Err::config, "cia402: cycle %u us, mode timeout %u us and SDO requests per cycle %d must be positive",
                       timing.cycle_us, timing.mode_timeout_us, timing.sdo_per_cycle);
  for (int i = 0; i < count; ++i) {
    if (drives[i].node < 1 || drives[i].node > 127 || !(drives[i].counts_per_unit > 0))
      return Error::make(Err::config, "cia402: drive '%s' node %d or %.3f counts per unit invalid", drives[i].name,
                         drives[i].node, drives[i].counts_per_unit);
    drives_[i] = Drive{};
    drives_[i].desc = drives[i];
    drives_[i].phase_since_us = now_us;
  }
  count_ = count;
  timing_ = timing;
  bus_ = &bus;
  now_us_ = next_sync_us_ = now_us;
  MAGPIE_TRY(bus.subscribe(kTpdo1Base, 0x780, &Cia402Master::on_tpdo1, this));
  MAGPIE_TRY(bus.subscribe(kTpdo2Base, 0x780, &Cia402Master::on_tpdo2, this));
  MAGPIE_TRY(bus.subscribe(kTpdo3Base, 0x780, &Cia402Master::on_tpdo3, this));
  MAGPIE_TRY(bus.subscribe(kSdoReplyBase, 0x780, &Cia402Master::on_sdo_reply, this));
  return bus.subscribe(kEmcyBase, 0x780, &Cia402Master::on_emcy, this);
}

Status Cia402Master::add_client(CycleClient fn, void* ctx) {
  if (client_count_ >= kMaxClients)
    return Error::make(Err::pool_exhausted, "pool 'cia402 clients' exhausted (%d)", kMaxClients);
  clients_[client_count_] = fn;
  client_ctx_[client_count_] = ctx;
  ++client_count_;
  return {};
}

Cia402Master::Drive* Cia402Master::find(std::uint8_t node) {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].desc.node == node) return &drives_[i];
  return nullptr;
}

Cia402Master::Drive* Cia402Master::from(bool well_formed, std::uint8_t node) {
  if (!well_formed) {
    ++bad_frames_;
    return nullptr;
  }
  Drive* d = find(node);
  if (d == nullptr) ++unknown_;
  return d;
}

void Cia402Master::fail(Drive& d, Phase p, const Error& why) {
  d.phase = p;
  d.error = why;
  d.fault_new = true;
  ++d.faults;
}

void Cia402Master::on_tpdo1(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto p = parse_tpdo1(f);
  Drive* d = m->from(p.has_value(), p ? p->node : 0);
  if (d == nullptr) return;
  const auto s = decode_statusword(p->statusword);
  if (!s) {  // a statusword no state matches: the frame is not trusted at all
    ++m->bad_frames_;
    return;
  }
  d->statusword = p->statusword;
  d->state = *s;
  d->mode = p->mode;
  d->status_heard = true;
  if (d->phase == Phase::enabled && *s != PowerState::operation_enabled) {
    char emcy[40] = "";
    if (d->emcy_code != kEmcyNoError) std::snprintf(emcy, sizeof emcy, " (EMCY 0x%04X)", d->emcy_code);
    m->fail(*d, Phase::faulted,
            Error::make(Err::hardware, "drive node %d (%s) left operation_enabled: %s%s%s", d->desc.node, d->desc.name,
                        power_state_name(*s), (p->statusword & kStatusFollowingError) ? " following error" : "", emcy));
  } else if ((d->phase == Phase::enabling || d->phase == Phase::enabled) && p->mode != kModeCsp) {
    m->fail(*d, d->phase == Phase::enabled ? Phase::faulted : Phase::failed,
            Error::make(Err::hardware, "drive node %d (%s) left mode %d: shows mode %d (%s)", d->desc.node,
                        d->desc.name, kModeCsp, p->mode, mode_name(p->mode)));
  }
}

void Cia402Master::on_tpdo2(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto p = parse_tpdo2(f);
  Drive* d = m->from(p.has_value(), p ? p->node : 0);
  if (d == nullptr) return;
  d->position = p->position;
  d->velocity = p->velocity;
  d->actual_heard = true;
}

void Cia402Master::on_emcy(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto e = parse_emcy(f);
  Drive* d = m->from(e.has_value(), e ? e->node : 0);
  if (d == nullptr) return;
  d->emcy_code = e->code;
  if (e->code == kEmcyNoError) return;  // error reset: the fault itself shows in the statusword
  ++d->emcy_count;
  if (d->phase == Phase::enabled || d->phase == Phase::enabling)
    m->fail(*d, Phase::faulted,
            Error::make(Err::hardware, "drive node %d (%s) EMCY 0x%04X%s register 0x%02X", d->desc.node, d->desc.name,
                        e->code, e->code == kEmcyFollowingError ? " following error" : "", e->error_register));
}

// ---- joint torque ----------------------------------------------------------------------------
void Cia402Master::torque_fail(Drive& d, bool final, const Error& why, bool transfer) {
  // Named once until it clears: a reading's trouble by a good reading, a transfer's by a transfer
  // that succeeds (a drive that keeps reading out of range is not named at every standstill).
  bool& failing = transfer ? d.sdo_failing : d.torque_failing;
  if (!failing) d.torque_error_new = true;
  failing = true;
  d.torque_error = why;
  d.torque_sync = 0;  // no good reading now
  if (final) d.torque_final = true;
  // A drive that cannot work without its torque (the gripper's force) is faulted by it.
  if (d.desc.torque_required && why.code != Err::timeout && d.phase != Phase::faulted && d.phase != Phase::failed)
    fail(d, Phase::faulted, why);
}

void Cia402Master::on_tpdo3(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto p = parse_tpdo3(f);
  Drive* d = m->from(p.has_value(), p ? p->node : 0);
  if (d == nullptr) return;
  d->torque_heard_sync = m->syncs_;
  if (d->torque_final || !d->torque_scaled()) return;  // no scale for it (yet)
  if (std::abs(static_cast<int>(p->torque)) > d->max_torque) {
    ++d->torque_dropped;
    m->torque_fail(*d, false,
                   Error::make(Err::out_of_range,
                               "drive node %d (%s) torque actual %d per mille is beyond its max torque %u: reading dropped",
                               d->desc.node, d->desc.name, p->torque, d->max_torque));
    return;
  }
  d->torque = p->torque;
  d->torque_sync = m->syncs_;
  d->torque_failing = false;
  ++d->torque_readings;
}

void Cia402Master::on_sdo_reply(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto r = parse_sdo_reply(f);
  const bool ours = !f.extended && !f.rtr && f.id > kSdoReplyBase && f.id <= kSdoReplyBase + 127;
  Drive* d = ours ? m->find(static_cast<std::uint8_t>(f.id - kSdoReplyBase)) : nullptr;
  if (!r) {
    ++m->bad_frames_;
    if (d != nullptr && d->sdo.busy) {  // the transfer cannot go on: not one an expedited client takes
      d->sdo.busy = false;
      m->torque_fail(*d, true,
                     Error::make(Err::corrupt_data, "drive node %d (%s) SDO reply 0x%02X to 0x%04X sub %d not understood",
                                 d->desc.node, d->desc.name, f.data[0], d->sdo.index, d->sdo.subindex),
                     true);
    }
    return;
  }
  if (d == nullptr) {
    ++m->unknown_;
    return;
  }
  SdoTransfer& t = d->sdo;
  if (!t.busy || r->index != t.index || r->subindex != t.subindex) {  // nothing asked for it
    ++m->bad_frames_;
    return;
  }
  t.busy = false;
  const char* what = t.upload ? "reading" : "writing";
  if (r->abort) {
    ++d->sdo_aborts;
    m->torque_fail(*d, true,
                   Error::make(Err::hardware, "drive node %d (%s) SDO abort 0x%08X (%s) %s 0x%04X sub %d", d->desc.node,
                               d->desc.name, r->abort_code, sdo_abort_text(r->abort_code), what, t.index, t.subindex),
                   true);
    return;
  }
  if (r->upload != t.upload) {
    m->torque_fail(*d, true,
                   Error::make(Err::corrupt_data, "drive node %d (%s) SDO reply to %s 0x%04X sub %d is a %s reply",
                               d->desc.node, d->desc.name, what, t.index, t.subindex, r->upload ? "read" : "write"),
                   true);
    return;
  }
  if (t.index == kObjRatedTorque) {
    if (r->value == 0) {
      m->torque_fail(*d, true, Error::make(Err::out_of_range, "drive node %d (%s) rated torque 0x6076 is 0 mN m",
                                           d->desc.node, d->desc.name),
                     true);
      return;
    }
    d->rated_torque_mnm = r->value;
  } else if (t.index == kObjMaxTorque && !t.upload) {  // the client's max torque, confirmed
    d->max_torque = static_cast<std::uint16_t>(t.value);
    d->max_known = true;
  } else if (t.index == kObjMaxTorque) {
    if (r->value == 0 || r->value > 32767) {
      m->torque_fail(*d, true, Error::make(Err::out_of_range, "drive node %d (%s) max torque 0x6072 is %u per mille",
                                           d->desc.node, d->desc.name, r->value),
                     true);
      return;
    }
    d->max_torque = static_cast<std::uint16_t>(r->value);
    d->max_known = true;
  } else if (t.index == kObjTpdo3Comm) {
    d->tpdo3_valid = (t.value & kPdoInvalid) == 0;
    d->tpdo3_since_sync = m->syncs_;
  }
  d->sdo_failing = false;
}

void Cia402Master::sdo_start(Drive& d, bool upload, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                             std::uint8_t size, std::uint64_t now_us) {
  d.sdo = SdoTransfer{true, upload, index, sub, value, now_us};
  ++sdo_started_;
  send(upload ? sdo_read_frame(SdoRead{d.desc.node, index, sub})
              : sdo_write_frame(SdoWrite{d.desc.node, index, sub, value, size}));
}

// Once per SYNC cycle: the transfer in flight timed out, or the next one the torque needs.
void Cia402Master::step_torque(Drive& d, std::uint64_t now_us) {
  if (d.sdo.busy) {
    if (now_us - d.sdo.sent_us <= timing_.sdo_timeout_us) return;
    d.sdo.busy = false;
    ++d.sdo_timeouts;
    d.sdo_hold_until_us = now_us + timing_.sdo_retry_us;
    torque_fail(d, false,
                Error::make(Err::timeout, "drive node %d (%s) no SDO reply in %u ms %s 0x%04X sub %d", d.desc.node,
                            d.desc.name, timing_.sdo_timeout_us / 1000, d.sdo.upload ? "reading" : "writing", d.sdo.index,
                            d.sdo.subindex),
                true);
    return;
  }
  if (!d.desc.torque || d.torque_final || !d.pdo_heard() || d.silent || now_us < d.sdo_hold_until_us) return;
  const bool may_start = sdo_started_ < timing_.sdo_per_cycle;  // else the next cycle
  if (d.rated_torque_mnm == 0) {
    if (may_start) sdo_start(d, true, kObjRatedTorque, 0, 0, 4, now_us);
    return;
  }
  if (!d.max_known) {
    if (may_start) sdo_start(d, true, kObjMaxTorque, 0, 0, 2, now_us);
    return;
  }
  if (d.max_wanted && d.max_torque != d.max_torque_wanted) {  // u16: a 2-byte download
    if (may_start) sdo_start(d, false, kObjMaxTorque, 0, d.max_torque_wanted, 2, now_us);
    return;
  }
  if (d.want_torque != d.tpdo3_valid) {
    if (may_start)
      sdo_start(d, false, kObjTpdo3Comm, 1, (kTpdo3Base + d.desc.node) | (d.want_torque ? 0 : kPdoInvalid), 4, now_us);
    return;
  }
  const std::uint64_t heard = std::max(d.tpdo3_since_sync, d.torque_heard_sync);
  if (d.want_torque && d.tpdo3_valid && syncs_ - heard > timing_.torque_missing_syncs && !d.torque_failing)
    torque_fail(d, false,
                Error::make(Err::hardware, "drive node %d (%s) sends no torque actual (TPDO3) %u SYNC cycles after it was made valid",
                            d.desc.node, d.desc.name, timing_.torque_missing_syncs));
}

bool Cia402Master::torque(int i, double& nm) const {
  const Drive& d = drives_[i];
  if (d.torque_final || d.torque_sync == 0 || !d.torque_scaled() || syncs_ - d.torque_sync > timing_.torque_fresh_syncs)
    return false;
  nm = d.torque * 1e-6 * d.rated_torque_mnm;  // per mille of mN m
  return true;
}

int Cia402Master::take_torque_error() { return take_flag(&Drive::torque_error_new); }

void Cia402Master::send(const CanFrame& f) {
  if (!bus_->send(f)) ++tx_dropped_;
}

void Cia402Master::step_drive(Drive& d, std::uint64_t now_us) {
  switch (d.phase) {
    case Phase::waiting:
      d.controlword = kCwDisableVoltage;
      if (d.pdo_heard() && !d.silent) {  // from this cycle on its RPDO1 carries mode 8
        d.phase = Phase::set_mode;
        d.phase_since_us = now_us;
      }
      break;
    case Phase::set_mode:
      if (d.mode == kModeCsp) {
        d.phase = Phase::enabling;
        d.phase_since_us = now_us;
        d.resets = 0;
        step_drive(d, now_us);  // the walk's first controlword goes out this cycle
        return;
      }
      if (now_us - d.phase_since_us > timing_.mode_timeout_us)
        fail(d, Phase::failed,
             Error::make(Err::hardware, "drive node %d (%s) shows mode %d (%s), not %d (%s), %u ms after it was sent",
                         d.desc.node, d.desc.name, d.mode, mode_name(d.mode), kModeCsp, mode_name(kModeCsp),
                         timing_.mode_timeout_us / 1000));
      break;
    case Phase::enabling: {
      if (d.state == PowerState::operation_enabled) {
        d.phase = Phase::enabled;
        d.controlword = kCwEnableOperation;
        break;
      }
      if (now_us - d.phase_since_us > timing_.enable_timeout_us) {
        fail(d, Phase::failed,
             Error::make(Err::timeout, "drive node %d (%s) not enabled in %u ms: stuck in %s", d.desc.node, d.desc.name,
                         timing_.enable_timeout_us / 1000, power_state_name(d.state)));
        break;
      }
      std::uint16_t cw = walk_controlword(d.state);
      if (cw == kCwFaultReset) {
        if (d.controlword & kCwFaultReset) {
          cw = kCwDisableVoltage;  // bit 7 low again, so the next reset is an edge
        } else if (d.resets >= timing_.fault_resets) {
          fail(d, Phase::failed,
               Error::make(Err::hardware, "drive node %d (%s) still in fault after %d fault resets (EMCY 0x%04X)",
                           d.desc.node, d.desc.name, d.resets, d.emcy_code));
          break;
        } else {
          ++d.resets;
        }
      }
      d.controlword = cw;
      break;
    }
    case Phase::enabled: d.controlword = kCwEnableOperation; break;
    case Phase::faulted:
    case Phase::failed: d.controlword = kCwSwitchOn; break;  // disable operation: hold, power stays
  }
  if (d.phase != Phase::enabled) d.target = d.position;  // no jump when it is enabled
}

void Cia402Master::cycle(std::uint64_t now_us, const HeartbeatMonitor& nodes) {
  now_us_ = now_us;
  for (int i = 0; i < count_; ++i) {
    Drive& d = drives_[i];
    d.silent = false;
    for (int k = 0; k < nodes.count(); ++k)
      if (nodes.node(k).desc.id == d.desc.node) d.silent = nodes.node(k).silent;
    if (d.silent && (d.phase == Phase::set_mode || d.phase == Phase::enabling || d.phase == Phase::enabled))
      fail(d, Phase::faulted,
           Error::make(Err::hardware, "drive node %d (%s) silent: no heartbeat for %u ms", d.desc.node, d.desc.name,
                       nodes.timeout_ms()));
  }
  if (now_us < next_sync_us_) return;
  next_sync_us_ += timing_.cycle_us;
  if (next_sync_us_ <= now_us) next_sync_us_ = now_us + timing_.cycle_us;
  for (int i = 0; i < count_; ++i) step_drive(drives_[i], now_us);
  for (int c = 0; c < client_count_; ++c) clients_[c](client_ctx_[c], now_us);
  sdo_started_ = 0;
  for (int i = 0; i < count_; ++i) step_torque(drives_[i], now_us);
  for (int i = 0; i < count_; ++i) {
    const Drive& d = drives_[i];
    if (!d.pdo_heard()) continue;
    send(rpdo1_frame(ControlPdo{d.desc.node, d.controlword, kModeCsp}));
    send(rpdo2_frame(TargetPdo{d.desc.node, d.target}));
  }
  send(sync_frame());
  ++syncs_;
}

void Cia402Master::enable(std::uint64_t now_us) {
  for (int i = 0; i < count_; ++i) {
    Drive& d = drives_[i];
    if (d.phase != Phase::faulted && d.phase != Phase::failed) continue;
    d.phase = Phase::waiting;
    d.phase_since_us = now_us;
    d.error = Error{};
    d.fault_new = false;
    d.resets = 0;
    d.status_heard = d.actual_heard = false;  // fresh TPDOs first: the drive may have rebooted meanwhile
    // Its torque set up afresh too (a rebooted drive has TPDO3 off again).
    d.rated_torque_mnm = 0;
    d.max_torque = 0;
    d.max_known = false;
    d.tpdo3_valid = false;
    d.torque_sync = 0;
    d.torque_final = d.torque_failing = d.sdo_failing = d.torque_error_new = false;
    d.sdo = SdoTransfer{};
    d.sdo_hold_until_us = 0;
  }
}

void Cia402Master::set_target(int i, double units) {
  Drive& d = drives_[i];
  if (d.phase != Phase::enabled) return;  // only an enabled drive takes set-points
  d.target = static_cast<std::int32_t>(std::lround(units * d.desc.counts_per_unit));
}

bool Cia402Master::all_enabled() const {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].phase != Phase::enabled) return false;
  return true;
}

int Cia402Master::first_fault() const {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].phase == Phase::faulted || drives_[i].phase == Phase::failed || drives_[i].silent) return i;
  return -1;
}

int Cia402Master::take_new_fault() { return take_flag(&Drive::fault_new); }

int Cia402Master::take_flag(bool Drive::*flag) {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].*flag) {
      drives_[i].*flag = false;
      return i;
    }
  return -1;
}

}  // namespace magpie::hal::canopen
