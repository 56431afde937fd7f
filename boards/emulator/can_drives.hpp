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
// The gripper's and the wheels' nodes are the same CiA 402 drives when those devices run over
// CAN (else they only beat, and the devices move through the HAL), with their own motors: the
// gripper's position is the jaws' opening (EmuGripper follows the set-point at its speed), its
// rated force 0x6076 40 N (mN) and max torque 0x6072 the force limit the master writes
// (0..1000 per mille, 1000 at boot; the squeeze is at that limit), torque actual 0x6077 the
// pads' force (per mille of rated, clamped to the limit as a current-limited drive's is), each
// pad's contact in statusword bits 14 and 15; no following-error fault (a blocked pad is the
// force limit at work, a lost grip the mission's to judge). Its fault keeps the grip (the jaws' drive is self
// locking). A wheel's position is its encoder's count of the wheel's turn, its motor a position
// loop: each set-point is where the wheel should be one SYNC cycle after it came, so the wheel
// runs at the set-points' own speed (their difference over a cycle) plus a correction of its
// error against that line, no faster than it can brake to it within the base's acceleration; the bumper is in bit 14 of both wheel drives; a following error beyond
// kWheelFollowingWindow. Any drive's SDO server may be made to abort every request (fault
// sdo_abort NODE: 0x08000022, not possible in the present device state).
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
  static constexpr double kWheelFollowingWindow = 0.5;     // [rad of the wheel]
  static constexpr std::uint32_t kGripperRatedForceMn = 40000;  // 0x6076 of the gripper drive [mN]
  static constexpr std::uint32_t kWheelRatedTorqueMnm = 5000;   // 0x6076 of a wheel drive [mN m]
  // Rated torque of each joint's drive [mN m], at the joint (integrated joint modules: the
  // drive reports the output torque); max torque 300 % of rated.
  static constexpr std::uint32_t kRatedTorqueMnm[kArmJoints] = {50000, 50000, 32000, 16000, 16000, 8000};
  static constexpr std::uint16_t kMaxTorquePermille = 3000;
  // Torque actual [per thousand of rated] as node's drive measures it now (0 for no joint drive).
  std::int16_t torque_actual(int node) const;
  // A torque fault on node (0: none): its torque actual reads 32767 per mille (beyond its max
  // torque) in TPDO3 and by SDO, as a drive with a broken current sensor might.
  void set_torque_fault(int node) { torque_fault_node_ = node; }
  // The nodes of `nodes` on drive bus `bus_index`. `arm` is the joints' motors (their position
  // is the drives' position actual), `gripper` the jaws', `wheels` the wheels'; nullptr: that
  // device is not driven over CAN (its nodes only beat).
  Status attach(hal::MemoryCanEnd& bus, const hal::CanNodesDesc& nodes, int bus_index, EmuArm* arm,
                EmuGripper* gripper = nullptr, EmuWheels* wheels = nullptr);
  // An SDO server that aborts every request (0: none).
  void set_sdo_abort(int node) { sdo_abort_node_ = node; }
  // Advances to now: following errors, received frames act, due heartbeats and TPDOs go out.
  void step(std::uint64_t now_us);
  void set_silent(int node) { silent_node_ = node; }
  // A drive fault on node (0: none): the drive enters Fault with EMCY 0x2310 and a fault reset
  // is refused until it is cleared.
  void set_drive_fault(int node);
  hal::canopen::NmtState state_of(int node) const;
  // The CiA 402 side of a driven node (nothing for a node that only beats).
  struct Servo {
    hal::canopen::PowerState state = hal::canopen::PowerState::not_ready;
    std::uint16_t controlword = 0;
    std::int8_t mode = 0;
    bool following_error = false;
    std::uint32_t rpdos = 0, syncs = 0, sdo_aborts = 0;  // rpdos: RPDO1 and RPDO2 taken
    bool tpdo3 = false;        // TPDO3 (torque actual) valid: sent on each SYNC
    std::uint16_t max_torque = 0;  // 0x6072 [per mille of rated]
    double target = 0;             // the last RPDO2 target taken [rad or m]
    double prev_target = 0;        // the one before (a wheel's speed feed-forward)
    std::uint64_t target_us = 0;   // when the last target came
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
  enum class Kind : std::uint8_t { beat_only, joint, gripper, wheel };
  struct Node {
    std::uint8_t id = 0;
    Kind kind = Kind::beat_only;
    int wheel = -1;  // 0 left, 1 right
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
  // The motor behind a drive: its position [rad or m], the set-point, braking, following error.
  double motor_position(const Node& n) const;
  void motor_target(Node& n, double target);
  bool following_error(const Node& n) const;
  std::uint32_t rated_torque(const Node& n) const;
  bool faulty(const Node& n) const;
  double wheel_speed(const Node& n) const;  // a wheel drive's position loop [rad/s]
  // The SDO server's answer to an upload or download request.
  void sdo_upload(Node& n, const hal::canopen::SdoRead& r, hal::canopen::SdoReply& out) const;
  void sdo_download(Node& n, const hal::canopen::SdoWrite& w, hal::canopen::SdoReply& out);

  hal::MemoryCanEnd* bus_ = nullptr;
  EmuArm* arm_ = nullptr;
  EmuGripper* gripper_ = nullptr;
  EmuWheels* wheels_ = nullptr;
  int sdo_abort_node_ = 0;
  std::uint32_t sync_period_us_ = 10000;
  Node nodes_[hal::canopen::HeartbeatMonitor::kMaxNodes];
  int count_ = 0;
  std::uint32_t heartbeat_ms_ = 0;
  int silent_node_ = 0;
  int fault_node_ = 0;
  int torque_fault_node_ = 0;
  std::uint64_t now_us_ = 0;
};

}  // namespace magpie::emu
