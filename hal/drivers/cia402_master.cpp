#include "hal/drivers/cia402_master.hpp"

#include <cmath>
#include <cstdio>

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
  if (timing.cycle_us == 0 || timing.mode_timeout_us == 0)
    return Error::make(Err::config, "cia402: cycle %u us and mode timeout %u us must be positive", timing.cycle_us,
                       timing.mode_timeout_us);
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
  return bus.subscribe(kEmcyBase, 0x780, &Cia402Master::on_emcy, this);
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
  if (client_) client_(client_ctx_, now_us);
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

int Cia402Master::take_new_fault() {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].fault_new) {
      drives_[i].fault_new = false;
      return i;
    }
  return -1;
}

}  // namespace magpie::hal::canopen
