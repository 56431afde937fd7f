// CiA 402 (the CANopen drive profile) over CiA 301: the pieces a master needs to bring servo
// drives to Operation enabled in cyclic synchronous position mode and to stream set-points.
//
// COB-IDs (the predefined connection set): SYNC 0x080, EMCY 0x080 + node, TPDO1 0x180 + node,
// RPDO1 0x200 + node, TPDO2 0x280 + node, RPDO2 0x300 + node, SDO server->client 0x580 + node,
// client->server 0x600 + node.
// The fixed PDO map (little-endian; the master sends its RPDOs before each SYNC, the drive
// sends both TPDOs on each SYNC):
//   RPDO1 (master -> drive, 3 bytes): controlword 0x6040 (u16), modes of operation 0x6060 (i8)
//   RPDO2 (master -> drive, 4 bytes): target position 0x607A (i32, counts)
//   TPDO1 (drive -> master, 3 bytes): statusword 0x6041 (u16), modes of operation display 0x6061 (i8)
//   TPDO2 (drive -> master, 8 bytes): position actual 0x6064 (i32, counts), velocity actual
//                                     0x606C (i32, counts/s)
//   TPDO3 (drive -> master, 2 bytes): torque actual 0x6077 (i16, per thousand of the rated
//                                     torque 0x6076), sent on SYNC only while the master has
//                                     made it valid (0x1802 sub 1, bit 31 clear); off at boot
// The mode (8 = cyclic synchronous position) travels in every RPDO1; EMCY frames carry an
// error code (u16), the error register (u8) and 5 vendor bytes. Expedited SDO downloads and
// uploads (1, 2 or 4 bytes) and their replies are here for objects outside the PDO map (the
// rated torque 0x6076 and max torque 0x6072 the master reads at start-up, TPDO3's COB-ID).
#pragma once
#include <cstdint>
#include <optional>

#include "hal/can.hpp"

namespace magpie::hal::canopen {

inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdo1Base = 0x180;
inline constexpr std::uint32_t kRpdo1Base = 0x200;
inline constexpr std::uint32_t kTpdo2Base = 0x280;
inline constexpr std::uint32_t kRpdo2Base = 0x300;
inline constexpr std::uint32_t kTpdo3Base = 0x380;
inline constexpr std::uint32_t kSdoReplyBase = 0x580;
inline constexpr std::uint32_t kSdoRequestBase = 0x600;

inline constexpr std::uint16_t kObjControlword = 0x6040;
inline constexpr std::uint16_t kObjStatusword = 0x6041;
inline constexpr std::uint16_t kObjModeOfOperation = 0x6060;
inline constexpr std::uint16_t kObjModeDisplay = 0x6061;
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;
inline constexpr std::uint16_t kObjPositionActual = 0x6064;
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;
inline constexpr std::uint16_t kObjMaxTorque = 0x6072;     // u16, per thousand of the rated torque
inline constexpr std::uint16_t kObjRatedTorque = 0x6076;   // u32, mN m
inline constexpr std::uint16_t kObjTorqueActual = 0x6077;  // i16, per thousand of the rated torque
inline constexpr std::uint16_t kObjTpdo3Comm = 0x1802;     // TPDO3 communication parameter; sub 1: COB-ID
inline constexpr std::uint32_t kPdoInvalid = 0x80000000u;  // COB-ID bit 31: the PDO is not valid (off)
inline constexpr std::int8_t kModeNone = 0;
inline constexpr std::int8_t kModeCsp = 8;  // cyclic synchronous position
const char* mode_name(std::int8_t mode);

// EMCY error codes the drives here raise (CiA 301 / CiA 402).
inline constexpr std::uint16_t kEmcyNoError = 0x0000;
inline constexpr std::uint16_t kEmcyOverCurrent = 0x2310;
inline constexpr std::uint16_t kEmcyFollowingError = 0x8611;
// SDO abort codes (CiA 301).
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommand = 0x05040001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;
const char* sdo_abort_text(std::uint32_t code);

// ---- the power drive system state machine (statusword 0x6041, controlword 0x6040) -----------
enum class PowerState : std::uint8_t {
  not_ready,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
};
const char* power_state_name(PowerState s);

// Statusword bits 0-3, 5, 6 give the state (bit 4 voltage enabled, bit 9 remote and bits 10-15
// are left out); a statusword no state matches gives nothing.
struct StateCode {
  std::uint16_t mask, value;
  PowerState state;
};
inline constexpr StateCode kStateCodes[] = {
    {0x004F, 0x0000, PowerState::not_ready},
    {0x004F, 0x0040, PowerState::switch_on_disabled},
    {0x006F, 0x0021, PowerState::ready_to_switch_on},
    {0x006F, 0x0023, PowerState::switched_on},
    {0x006F, 0x0027, PowerState::operation_enabled},
    {0x006F, 0x0007, PowerState::quick_stop_active},
    {0x004F, 0x000F, PowerState::fault_reaction_active},
    {0x004F, 0x0008, PowerState::fault},
};
std::optional<PowerState> decode_statusword(std::uint16_t sw);
inline constexpr std::uint16_t kStatusRemote = 0x0200;          // bit 9
inline constexpr std::uint16_t kStatusFollowing = 0x1000;       // bit 12 in CSP: drive follows the target
inline constexpr std::uint16_t kStatusFollowingError = 0x2000;  // bit 13 in CSP
// Bits 14 and 15 are manufacturer-specific; the drives here use them for what their inputs sense:
// the gripper's drive each pad's contact (14 the first pad, 15 the second), a wheel's drive the
// base's bumper switch, wired to both wheel drives (14).
inline constexpr std::uint16_t kStatusPadContact0 = 0x4000;
inline constexpr std::uint16_t kStatusPadContact1 = 0x8000;
inline constexpr std::uint16_t kStatusBumper = 0x4000;

// Controlword commands (CiA 402 table "device control commands").
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;  // also "disable operation" from Operation enabled
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;  // acts on the rising edge of bit 7

// The walk to Operation enabled: in each state, the command that takes the drive one step on.
// Fault is left by a fault reset (the master sends 0 between attempts, so each one is an edge);
// Fault reaction active and Not ready pass on their own.
struct WalkStep {
  PowerState state;
  std::uint16_t controlword;
};
inline constexpr WalkStep kWalkToEnabled[] = {
    {PowerState::not_ready, kCwDisableVoltage},
    {PowerState::switch_on_disabled, kCwShutdown},
    {PowerState::ready_to_switch_on, kCwSwitchOn},
    {PowerState::switched_on, kCwEnableOperation},
    {PowerState::operation_enabled, kCwEnableOperation},
    {PowerState::quick_stop_active, kCwDisableVoltage},
    {PowerState::fault_reaction_active, kCwDisableVoltage},
    {PowerState::fault, kCwFaultReset},
};
std::uint16_t walk_controlword(PowerState s);

// What a drive does with a controlword in a state (the drive side of the same table, for the
// emulator's drives): the next state, or the same one if the command does not apply.
PowerState apply_controlword(PowerState s, std::uint16_t cw, std::uint16_t previous_cw);

// ---- frames -------------------------------------------------------------------------------
CanFrame sync_frame();
// Each PDO parses only from its own COB-ID range (11-bit, node 1..127, no RTR) at its own
// length; anything else gives nothing.
struct ControlPdo {  // RPDO1
  std::uint8_t node;
  std::uint16_t controlword;
  std::int8_t mode;  // modes of operation
};
struct TargetPdo {  // RPDO2
  std::uint8_t node;
  std::int32_t target;  // target position [counts]
};
struct StatusPdo {  // TPDO1
  std::uint8_t node;
  std::uint16_t statusword;
  std::int8_t mode;  // modes of operation display
};
struct ActualPdo {  // TPDO2
  std::uint8_t node;
  std::int32_t position;  // position actual [counts]
  std::int32_t velocity;  // velocity actual [counts/s]
};
struct TorquePdo {  // TPDO3
  std::uint8_t node;
  std::int16_t torque;  // torque actual [per thousand of the rated torque]
};
inline constexpr std::uint8_t kRpdo1Bytes = 3, kRpdo2Bytes = 4, kTpdo1Bytes = 3, kTpdo2Bytes = 8, kTpdo3Bytes = 2;
CanFrame rpdo1_frame(const ControlPdo& p);
CanFrame rpdo2_frame(const TargetPdo& p);
CanFrame tpdo1_frame(const StatusPdo& p);
CanFrame tpdo2_frame(const ActualPdo& p);
CanFrame tpdo3_frame(const TorquePdo& p);
std::optional<ControlPdo> parse_rpdo1(const CanFrame& f);
std::optional<TargetPdo> parse_rpdo2(const CanFrame& f);
std::optional<StatusPdo> parse_tpdo1(const CanFrame& f);
std::optional<ActualPdo> parse_tpdo2(const CanFrame& f);
std::optional<TorquePdo> parse_tpdo3(const CanFrame& f);

struct Emcy {
  std::uint8_t node;
  std::uint16_t code;
  std::uint8_t error_register;
};
CanFrame emcy_frame(const Emcy& e);
std::optional<Emcy> parse_emcy(const CanFrame& f);

// Expedited SDO: a download (write) of 1, 2 or 4 bytes, and the server's reply.
struct SdoWrite {
  std::uint8_t node;
  std::uint16_t index;
  std::uint8_t subindex;
  std::uint32_t value;
  std::uint8_t size;  // 1, 2 or 4
};
CanFrame sdo_write_frame(const SdoWrite& w);
std::optional<SdoWrite> parse_sdo_write(const CanFrame& f);  // server side; nothing if not an expedited download
// An upload (read) request: the server answers expedited (1-4 bytes) with the value.
struct SdoRead {
  std::uint8_t node;
  std::uint16_t index;
  std::uint8_t subindex;
};
CanFrame sdo_read_frame(const SdoRead& r);
std::optional<SdoRead> parse_sdo_read(const CanFrame& f);  // server side; nothing if not an upload request
// The server's reply: a download confirmed, an expedited upload with its value (size bytes,
// little-endian, zero-extended), or an abort with its code.
struct SdoReply {
  std::uint8_t node;
  std::uint16_t index;
  std::uint8_t subindex;
  bool abort;
  std::uint32_t abort_code;
  bool upload = false;     // an expedited upload's reply (else a download's)
  std::uint32_t value = 0;  // upload: the value
  std::uint8_t size = 0;    // upload: its bytes (1, 2 or 4)
};
CanFrame sdo_reply_frame(const SdoReply& r);
// Nothing for a frame that is not one of those three (a segmented transfer, an expedited
// upload without its size, a wrong length).
std::optional<SdoReply> parse_sdo_reply(const CanFrame& f);

}  // namespace magpie::hal::canopen
