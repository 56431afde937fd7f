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
  if (timing.cycle_us == 0 || timing.sdo_tries < 1)
    return Error::make(Err::config, "cia402: cycle %u us and %d SDO tries must be positive", timing.cycle_us,
                       timing.sdo_tries);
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
  MAGPIE_TRY(bus.subscribe(kTpdo1Base, 0x780, &Cia402Master::on_tpdo, this));
  MAGPIE_TRY(bus.subscribe(kEmcyBase, 0x780, &Cia402Master::on_emcy, this));
  return bus.subscribe(kSdoReplyBase, 0x780, &Cia402Master::on_sdo, this);
}

Cia402Master::Drive* Cia402Master::find(std::uint8_t node) {
  for (int i = 0; i < count_; ++i)
    if (drives_[i].desc.node == node) return &drives_[i];
  return nullptr;
}

void Cia402Master::fail(Drive& d, Phase p, const Error& why) {
  d.phase = p;
  d.error = why;
  d.fault_new = true;
  d.sdo_pending = false;
  ++d.faults;
}

void Cia402Master::on_tpdo(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto p = parse_pdo(f, kTpdo1Base);
  if (!p) {
    ++m->bad_frames_;
    return;
  }
  Drive* d = m->find(p->node);
  if (d == nullptr) {
    ++m->unknown_;
    return;
  }
  const auto s = decode_statusword(p->word);
  if (!s) {  // a statusword no state matches: the frame is not trusted at all
    ++m->bad_frames_;
    return;
  }
  d->statusword = p->word;
  d->state = *s;
  d->position = p->position;
  d->pdo_heard = true;
  if (d->phase == Phase::enabled && *s != PowerState::operation_enabled) {
    char emcy[40] = "";
    if (d->emcy_code != kEmcyNoError) std::snprintf(emcy, sizeof emcy, " (EMCY 0x%04X)", d->emcy_code);
    m->fail(*d, Phase::faulted,
            Error::make(Err::hardware, "drive node %d (%s) left operation_enabled: %s%s%s", d->desc.node, d->desc.name,
                        power_state_name(*s), (p->word & kStatusFollowingError) ? " following error" : "", emcy));
  }
}

void Cia402Master::on_emcy(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto e = parse_emcy(f);
  if (!e) {
    ++m->bad_frames_;
    return;
  }
  Drive* d = m->find(e->node);
  if (d == nullptr) {
    ++m->unknown_;
    return;
  }
  d->emcy_code = e->code;
  if (e->code == kEmcyNoError) return;  // error reset: the fault itself shows in the statusword
  ++d->emcy_count;
  if (d->phase == Phase::enabled || d->phase == Phase::enabling)
    m->fail(*d, Phase::faulted,
            Error::make(Err::hardware, "drive node %d (%s) EMCY 0x%04X%s register 0x%02X", d->desc.node, d->desc.name,
                        e->code, e->code == kEmcyFollowingError ? " following error" : "", e->error_register));
}

void Cia402Master::on_sdo(void* ctx, const CanFrame& f) {
  auto* m = static_cast<Cia402Master*>(ctx);
  const auto r = parse_sdo_reply(f);
  if (!r) {
    ++m->bad_frames_;
    return;
  }
  Drive* d = m->find(r->node);
  if (d == nullptr || !d->sdo_pending || r->index != kObjModeOfOperation || r->subindex != 0) {
    ++m->unknown_;  // a reply nobody asked for
    return;
  }
  d->sdo_pending = false;
  if (r->abort) {
    m->fail(*d, Phase::failed,
            Error::make(Err::hardware, "drive node %d (%s) aborted SDO write 0x6060:00 = %d: 0x%08X %s", d->desc.node,
                        d->desc.name, kModeCsp, r->abort_code, sdo_abort_text(r->abort_code)));
    return;
  }
  d->mode = kModeCsp;
  d->phase = Phase::enabling;
  d->phase_since_us = m->now_us_;
  d->resets = 0;
}

void Cia402Master::send(const CanFrame& f) {
  if (!bus_->send(f)) ++tx_dropped_;
}

void Cia402Master::send_mode(Drive& d, std::uint64_t now_us) {
  send(sdo_write_frame(SdoWrite{d.desc.node, kObjModeOfOperation, 0, static_cast<std::uint8_t>(kModeCsp), 1}));
  d.sdo_pending = true;
  d.sdo_sent_us = now_us;
  ++d.sdo_tries;
}

void Cia402Master::step_drive(Drive& d, std::uint64_t now_us) {
  switch (d.phase) {
    case Phase::waiting:
      d.controlword = kCwDisableVoltage;
      if (d.pdo_heard && !d.silent) {
        d.phase = Phase::set_mode;
        d.phase_since_us = now_us;
        d.sdo_tries = 0;
        send_mode(d, now_us);
      }
      break;
    case Phase::set_mode:
      if (d.sdo_pending && now_us - d.sdo_sent_us >= timing_.sdo_timeout_us) {
        if (d.sdo_tries < timing_.sdo_tries) {
          send_mode(d, now_us);
        } else {
          fail(d, Phase::failed,
               Error::make(Err::timeout, "drive node %d (%s): SDO write 0x6060:00 unanswered (%d tries of %u ms)",
                           d.desc.node, d.desc.name, d.sdo_tries, timing_.sdo_timeout_us / 1000));
        }
      }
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
    if (d.pdo_heard) send(rpdo1_frame(Pdo{d.desc.node, d.controlword, d.target}));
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
    d.pdo_heard = false;  // a fresh TPDO first: the drive may have rebooted meanwhile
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
