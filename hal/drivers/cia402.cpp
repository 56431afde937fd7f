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
    case 0x06010002: return "attempt to write a read only object";
    case 0x06090011: return "sub-index does not exist";
    case 0x08000022: return "not possible in the present device state";
  }
  return "abort";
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
CanFrame pdo_frame(std::uint32_t base, const Pdo& p) {
  CanFrame f = frame(base + p.node, 6);
  put16(f.data, p.word);
  put32(f.data + 2, static_cast<std::uint32_t>(p.position));
  return f;
}
}  // namespace
CanFrame rpdo1_frame(const Pdo& p) { return pdo_frame(kRpdo1Base, p); }
CanFrame tpdo1_frame(const Pdo& p) { return pdo_frame(kTpdo1Base, p); }

std::optional<Pdo> parse_pdo(const CanFrame& f, std::uint32_t base) {
  const std::uint8_t node = node_on(f, base);
  if (node == 0 || f.dlc != 6) return std::nullopt;
  return Pdo{node, get16(f.data), static_cast<std::int32_t>(get32(f.data + 2))};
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

CanFrame sdo_reply_frame(const SdoReply& r) {
  CanFrame f = frame(kSdoReplyBase + r.node, 8);
  f.data[0] = r.abort ? 0x80 : 0x60;
  put16(f.data + 1, r.index);
  f.data[3] = r.subindex;
  if (r.abort) put32(f.data + 4, r.abort_code);
  return f;
}

std::optional<SdoReply> parse_sdo_reply(const CanFrame& f) {
  const std::uint8_t node = node_on(f, kSdoReplyBase);
  if (node == 0 || f.dlc != 8 || (f.data[0] != 0x60 && f.data[0] != 0x80)) return std::nullopt;
  const bool abort = f.data[0] == 0x80;
  return SdoReply{node, get16(f.data + 1), f.data[3], abort, abort ? get32(f.data + 4) : 0};
}

}  // namespace magpie::hal::canopen
