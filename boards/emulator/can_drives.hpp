// The emulator's drives as CANopen nodes on its in-process bus: each boots (boot-up message),
// follows NMT commands and produces its heartbeat on the emulator clock. The joint nodes are
// CiA 402 servo drives (hal/drivers/cia402.hpp): the power state machine driven by the
// controlword and the mode of operation in RPDO1 (only 8, cyclic synchronous position, is
// taken; the mode display keeps the drive's mode otherwise), an SDO server for 0x6060 (the same
// mode; an abort for any other value or object), TPDO1 (statusword, mode display) and TPDO2
// (position actual, and velocity actual over the SYNC cycle) on each SYNC, and in Operation enabled the RPDO2 target
// position as the joint motor's set-point (EmuArm in servo mode follows it within the joint's
// speed limit). A PDO of the wrong length is dropped. A set-point the motor cannot follow
// (more than kFollowingWindow behind) is a following-error fault with EMCY 0x8611, as real
// drives do. Joint torque as a drive measures it: rated torque 0x6076 (mN m) and max torque
// 0x6072 by SDO upload, torque actual 0x6077 (per thousand of the rated torque, rounded: the
// resolution is rated / 1000) by SDO upload or in TPDO3 on each SYNC while the master has made
// TPDO3 valid (0x1802 sub 1, bit 31 clear; off at boot), from the emulated arm's joint torque
// (the same static holding torques and sensor noise the arm reports through the HAL).
// The gripper and wheel nodes still only beat: they move through the HAL.
// A node made silent (fault can_silent NODE) sends nothing and hears nothing.
#pragma once
#include <cstdint>

#include "boards/emulator/devices.hpp"
#include "hal/board.hpp"
#include "hal/drivers/canopen_nmt.hpp"
#include "hal/drivers/cia402.hpp"
#include "hal/drivers/memory_can.hpp"

namespace magpie::emu {

class EmuCanDrives {
 public:
  // How far the motor may lag its set-point before the drive faults [rad]: 3 cycles at full speed.
  static constexpr double kFollowingWindow = 0.1;
  // Rated torque of each joint's drive [mN m], at the joint (integrated joint modules: the
  // drive reports the output torque); max torque 300 % of rated.
  static constexpr std::uint32_t kRatedTorqueMnm[kArmJoints] = {50000, 50000, 32000, 16000, 16000, 8000};
  static constexpr std::uint16_t kMaxTorquePermille = 3000;
  // Torque actual [per thousand of rated] as node's drive measures it now (0 for no joint drive).
  std::int16_t torque_actual(int node) const;
  // A torque fault on node (0: none): its torque actual reads 32767 per mille (beyond its max
  // torque) in TPDO3 and by SDO, as a drive with a broken current sensor might.
  void set_torque_fault(int node) { torque_fault_node_ = node; }
  // `arm` is the joints' motors (their position is the drives' position actual), or nullptr.
  Status attach(hal::MemoryCanEnd& bus, const hal::CanNodesDesc& nodes, EmuArm* arm);
  // Advances to now: following errors, received frames act, due heartbeats and TPDOs go out.
  void step(std::uint64_t now_us);
  void set_silent(int node) { silent_node_ = node; }
  // A drive fault on node (0: none): the drive enters Fault with EMCY 0x2310 and a fault reset
  // is refused until it is cleared.
  void set_drive_fault(int node);
  hal::canopen::NmtState state_of(int node) const;
  // The CiA 402 side of a joint node (nothing for a node that is not a servo drive).
  struct Servo {
    hal::canopen::PowerState state = hal::canopen::PowerState::not_ready;
    std::uint16_t controlword = 0;
    std::int8_t mode = 0;
    bool following_error = false;
    std::uint32_t rpdos = 0, syncs = 0, sdo_aborts = 0;  // rpdos: RPDO1 and RPDO2 taken
    bool tpdo3 = false;        // TPDO3 (torque actual) valid: sent on each SYNC
    std::uint32_t tpdo3s = 0;  // TPDO3 frames sent
    // The velocity actual is the motor's mean velocity since the previous SYNC (the encoder's
    // difference over the cycle, as a drive measures it; the emulator's motor moves in steps).
    bool synced = false;
    double sync_q = 0;
    std::uint64_t sync_us = 0;
  };
  const Servo* servo_of(int node) const;
  std::uint16_t statusword_of(int node) const;

 private:
  static void on_nmt(void* ctx, const hal::CanFrame& f);
  static void on_sync(void* ctx, const hal::CanFrame& f);
  static void on_rpdo1(void* ctx, const hal::CanFrame& f);
  static void on_rpdo2(void* ctx, const hal::CanFrame& f);
  static void on_sdo(void* ctx, const hal::CanFrame& f);
  struct Node {
    std::uint8_t id = 0;
    hal::canopen::NmtState state = hal::canopen::NmtState::boot_up;
    bool booted = false;  // sent its boot-up message
    std::uint64_t next_beat_us = 0;
    int joint = -1;  // servo drive of this arm joint, or -1
    double counts_per_unit = 0;
    Servo servo;
  };
  Node* find(std::uint8_t id);
  Node* pdo_target(std::uint8_t id);
  bool hears(const Node& n) const { return n.id != silent_node_; }
  void enter_fault(Node& n, std::uint16_t emcy);
  std::uint16_t statusword(const Node& n) const;
  void hold(Node& n);
  std::int16_t torque_of(const Node& n) const;
  // The SDO server's answer to an upload or download request.
  void sdo_upload(Node& n, const hal::canopen::SdoRead& r, hal::canopen::SdoReply& out) const;
  void sdo_download(Node& n, const hal::canopen::SdoWrite& w, hal::canopen::SdoReply& out);

  hal::MemoryCanEnd* bus_ = nullptr;
  EmuArm* arm_ = nullptr;
  Node nodes_[hal::canopen::HeartbeatMonitor::kMaxNodes];
  int count_ = 0;
  std::uint32_t heartbeat_ms_ = 0;
  int silent_node_ = 0;
  int fault_node_ = 0;
  int torque_fault_node_ = 0;
  std::uint64_t now_us_ = 0;
};

}  // namespace magpie::emu
