#include "hal/drivers/cia402.hpp"

namespace magpie::hal::canopen {
namespace {
void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
// The node of an 11-bit data frame on base + 1..127, or 0.
std::uint8_t node_on(const CanFrame& f, std::uint32_t base) {
  if (f.extended || f.rtr || f.id <= base || f.id > base + 127) return 0;
  return static_cast<std::uint8_t>(f.id - base);
}
CanFrame frame(std::uint32_t id, std::uint8_t dlc) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}
}  // namespace

const char* sdo_abort_text(std::uint32_t code) {
  switch (code) {
    case kAbortTimeout: return "SDO protocol timed out";
    case kAbortCommand: return "command specifier not valid";
    case kAbortNoObject: return "object does not exist";
    case kAbortValueRange: return "value range exceeded";
    case kAbortReadOnly: return "attempt to write a read only object";
    case kAbortSubindex: return "sub-index does not exist";
    case kAbortDeviceState: return "not possible in the present device state";
  }
  return "abort";
}

const char* mode_name(std::int8_t mode) {
  switch (mode) {
    case 0: return "no mode";
    case 1: return "profile position";
    case 3: return "profile velocity";
    case 4: return "profile torque";
    case 6: return "homing";
    case 7: return "interpolated position";
    case 8: return "cyclic synchronous position";
    case 9: return "cyclic synchronous velocity";
    case 10: return "cyclic synchronous torque";
  }
  return "vendor or reserved mode";
}

const char* power_state_name(PowerState s) {
  switch (s) {
    case PowerState::not_ready: return "not_ready";
    case PowerState::switch_on_disabled: return "switch_on_disabled";
    case PowerState::ready_to_switch_on: return "ready_to_switch_on";
    case PowerState::switched_on: return "switched_on";
    case PowerState::operation_enabled: return "operation_enabled";
    case PowerState::quick_stop_active: return "quick_stop_active";
    case PowerState::fault_reaction_active: return "fault_reaction_active";
    case PowerState::fault: return "fault";
  }
  return "?";
}

std::optional<PowerState> decode_statusword(std::uint16_t sw) {
  for (const StateCode& c : kStateCodes)
    if ((sw & c.mask) == c.value) return c.state;
  return std::nullopt;
}

std::uint16_t walk_controlword(PowerState s) {
  for (const WalkStep& w : kWalkToEnabled)
    if (w.state == s) return w.controlword;
  return kCwDisableVoltage;
}

PowerState apply_controlword(PowerState s, std::uint16_t cw, std::uint16_t previous_cw) {
  const bool voltage = (cw & 0x0002) != 0;
  const bool quick_stop = voltage && (cw & 0x0004) == 0;  // bit 2 low while bit 1 high
  const bool reset_edge = (cw & kCwFaultReset) != 0 && (previous_cw & kCwFaultReset) == 0;
  const std::uint16_t cmd = cw & 0x000F;
  if (s == PowerState::fault) return reset_edge ? PowerState::switch_on_disabled : s;
  if (s == PowerState::not_ready || s == PowerState::fault_reaction_active) return s;  // they pass on their own
  if ((cw & kCwFaultReset) != 0) return s;  // bit 7 outside Fault: no command
  if (!voltage) return PowerState::switch_on_disabled;
  switch (s) {
    case PowerState::switch_on_disabled:
      return (cmd & 0x07) == 0x06 ? PowerState::ready_to_switch_on : s;
    case PowerState::ready_to_switch_on:
      if (quick_stop) return PowerState::switch_on_disabled;
      return (cmd & 0x07) == 0x07 ? PowerState::switched_on : s;
    case PowerState::switched_on:
      if (quick_stop) return PowerState::switch_on_disabled;
      if (cmd == 0x06) return PowerState::ready_to_switch_on;
      return cmd == 0x0F ? PowerState::operation_enabled : s;
    case PowerState::operation_enabled:
      if (quick_stop) return PowerState::quick_stop_active;
      if (cmd == 0x06) return PowerState::ready_to_switch_on;
      return cmd == 0x07 ? PowerState::switched_on : s;
    case PowerState::quick_stop_active:
      return s;  // left by disable voltage (above)
    default: return s;
  }
}

CanFrame sync_frame() { return frame(kSyncId, 0); }

namespace {
// A word (u16) and a mode (i8): RPDO1 and TPDO1.
static_assert(kRpdo1Bytes == 3 && kTpdo1Bytes == 3);
CanFrame word_mode_frame(std::uint32_t id, std::uint16_t word, std::int8_t mode) {
  CanFrame f = frame(id, kRpdo1Bytes);
  put16(f.data, word);
  f.data[2] = static_cast<std::uint8_t>(mode);
  return f;
}
}  // namespace

CanFrame rpdo1_frame(const ControlPdo& p) { return word_mode_frame(kRpdo1Base + p.node, p.controlword, p.mode); }
CanFrame tpdo1_frame(const StatusPdo& p) { return word_mode_frame(kTpdo1Base + p.node, p.statusword, p.mode); }
CanFrame rpdo2_frame(const TargetPdo& p) {
  CanFrame f = frame(kRpdo2Base + p.node, kRpdo2Bytes);
  put32(f.data, static_cast<std::uint32_t>(p.target));
  return f;
}
CanFrame tpdo3_frame(const TorquePdo& p) {
  CanFrame f = frame(kTpdo3Base + p.node, kTpdo3Bytes);
  put16(f.data, static_cast<std::uint16_t>(p.torque));
  return f;
}
CanFrame tpdo2_frame(const ActualPdo& p) {
  CanFrame f = frame(kTpdo2Base + p.node, kTpdo2Bytes);
  put32(f.data, static_cast<std::uint32_t>(p.position));
  put32(f.data + 4, static_cast<std::uint32_t>(p.velocity));
  return f;
}

namespace {
// A PDO on base + node with exactly `bytes` data bytes, decoded; else nothing.
template <class Pdo, class Decode>
std::optional<Pdo> parse_pdo(const CanFrame& f, std::uint32_t base, std::uint8_t bytes, Decode decode) {
  const std::uint8_t node = f.dlc == bytes ? node_on(f, base) : 0;
  if (node == 0) return std::nullopt;
  return decode(node, f.data);
}
std::int8_t mode_at(const std::uint8_t* d) { return static_cast<std::int8_t>(d[2]); }
std::int32_t i32_at(const std::uint8_t* d) { return static_cast<std::int32_t>(get32(d)); }
}  // namespace

std::optional<ControlPdo> parse_rpdo1(const CanFrame& f) {
  return parse_pdo<ControlPdo>(f, kRpdo1Base, kRpdo1Bytes,
                               [](std::uint8_t n, const std::uint8_t* d) { return ControlPdo{n, get16(d), mode_at(d)}; });
}
std::optional<TargetPdo> parse_rpdo2(const CanFrame& f) {
  return parse_pdo<TargetPdo>(f, kRpdo2Base, kRpdo2Bytes,
                              [](std::uint8_t n, const std::uint8_t* d) { return TargetPdo{n, i32_at(d)}; });
}
std::optional<StatusPdo> parse_tpdo1(const CanFrame& f) {
  return parse_pdo<StatusPdo>(f, kTpdo1Base, kTpdo1Bytes,
                              [](std::uint8_t n, const std::uint8_t* d) { return StatusPdo{n, get16(d), mode_at(d)}; });
}
std::optional<ActualPdo> parse_tpdo2(const CanFrame& f) {
  return parse_pdo<ActualPdo>(f, kTpdo2Base, kTpdo2Bytes, [](std::uint8_t n, const std::uint8_t* d) {
    return ActualPdo{n, i32_at(d), i32_at(d + 4)};
  });
}

std::optional<TorquePdo> parse_tpdo3(const CanFrame& f) {
  return parse_pdo<TorquePdo>(f, kTpdo3Base, kTpdo3Bytes, [](std::uint8_t n, const std::uint8_t* d) {
    return TorquePdo{n, static_cast<std::int16_t>(get16(d))};
  });
}

CanFrame emcy_frame(const Emcy& e) {
  CanFrame f = frame(kEmcyBase + e.node, 8);
  put16(f.data, e.code);
  f.data[2] = e.error_register;
  return f;
}

std::optional<Emcy> parse_emcy(const CanFrame& f) {
  const std::uint8_t node = node_on(f, kEmcyBase);
  if (node == 0 || f.dlc != 8) return std::nullopt;
  return Emcy{node, get16(f.data), f.data[2]};
}

CanFrame sdo_write_frame(const SdoWrite& w) {
  CanFrame f = frame(kSdoRequestBase + w.node, 8);
  // ccs 1 (download), expedited, size indicated: n = 4 - size bytes unused.
  f.data[0] = static_cast<std::uint8_t>(0x23 | ((4 - w.size) << 2));
  put16(f.data + 1, w.index);
  f.data[3] = w.subindex;
  put32(f.data + 4, w.value);
  return f;
}

std::optional<SdoWrite> parse_sdo_write(const CanFrame& f) {
  const std::uint8_t node = node_on(f, kSdoRequestBase);
  if (node == 0 || f.dlc != 8 || (f.data[0] & 0xE3) != 0x23) return std::nullopt;
  const std::uint8_t size = static_cast<std::uint8_t>(4 - ((f.data[0] >> 2) & 0x03));
  std::uint32_t v = get32(f.data + 4);
  if (size < 4) v &= (1u << (8 * size)) - 1;
  return SdoWrite{node, get16(f.data + 1), f.data[3], v, size};
}

CanFrame sdo_read_frame(const SdoRead& r) {
  CanFrame f = frame(kSdoRequestBase + r.node, 8);
  f.data[0] = 0x40;  // ccs 2: initiate upload
  put16(f.data + 1, r.index);
  f.data[3] = r.subindex;
  return f;
}

std::optional<SdoRead> parse_sdo_read(const CanFrame& f) {
  const std::uint8_t node = node_on(f, kSdoRequestBase);
  if (node == 0 || f.dlc != 8 || (f.data[0] & 0xE0) != 0x40) return std::nullopt;
  return SdoRead{node, get16(f.data + 1), f.data[3]};
}

CanFrame sdo_reply_frame(const SdoReply& r) {
  CanFrame f = frame(kSdoReplyBase + r.node, 8);
  // scs 2 (upload), expedited, size indicated: n = 4 - size bytes unused; scs 3: download done.
  f.data[0] = r.abort ? 0x80 : r.upload ? static_cast<std::uint8_t>(0x43 | ((4 - r.size) << 2)) : 0x60;
  put16(f.data + 1, r.index);
  f.data[3] = r.subindex;
  if (r.abort) put32(f.data + 4, r.abort_code);
  if (!r.abort && r.upload) put32(f.data + 4, r.value);
  return f;
}

std::optional<SdoReply> parse_sdo_reply(const CanFrame& f) {
  const std::uint8_t node = node_on(f, kSdoReplyBase);
  if (node == 0 || f.dlc != 8) return std::nullopt;
  const std::uint8_t cs = f.data[0];
  SdoReply r{node, get16(f.data + 1), f.data[3], false, 0};
  if (cs == 0x80) {
    r.abort = true;
    r.abort_code = get32(f.data + 4);
  } else if ((cs & 0xF3) == 0x43) {  // expedited upload, size indicated
    r.upload = true;
    r.size = static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03));
    r.value = get32(f.data + 4);
    if (r.size < 4) r.value &= (1u << (8 * r.size)) - 1;
  } else if (cs != 0x60) {
    return std::nullopt;
  }
  return r;
}

}  // namespace magpie::hal::canopen
