// A small CiA 402 master: it brings each drive to Operation enabled in cyclic synchronous
// position mode and exchanges the fixed PDOs (cia402.hpp) once per SYNC cycle.
//
// Per drive: wait until its heartbeat says operational and both its TPDOs were heard; the mode
// of operation (8, cyclic synchronous position) travels in every RPDO1, and the drive must show
// it in its mode display (TPDO1) within mode_timeout_us, or it fails with the mode it shows;
// walk the power state machine with the controlword table (fault reset on a fault, bounded
// resets, a timeout); then stream targets (RPDO2). A drive that leaves Operation enabled or
// mode 8, raises EMCY or falls silent is faulted, named, and stays so until enable() walks it
// up again. Its state is the statusword and mode display (TPDO1), the position and velocity
// actual values (TPDO2), all sampled by the drive on SYNC.
//
// Joint torque: once a drive's TPDOs are heard, the master reads its rated torque 0x6076 (mN m)
// and max torque 0x6072 (per thousand of rated) by SDO upload, one transfer per drive at a time
// (sdo_timeout_us; a timeout is tried again after sdo_retry_us, an abort is final until
// enable()), at most sdo_per_cycle requests a cycle so that turning six TPDO3s on or off does not
// burst the bus. While the client wants torque (want_torque(), the arm standing still) it makes
// each drive's TPDO3 (torque actual 0x6077 on SYNC) valid by an SDO download of 0x1802 sub 1,
// and invalid again when not. A reading is good for torque_fresh_syncs SYNC cycles; one beyond
// the drive's max torque is dropped and voids the drive's torque until the next good one. Each
// torque error is named once (take_torque_error); the drive keeps moving either way, unless the
// drive needs its torque (Cia402DriveDesc::torque_required, the gripper's force): then every
// torque error but a timeout faults it like an EMCY. A client may set a drive's max torque
// 0x6072 (set_max_torque: the gripper's force limit), written by SDO download whenever it
// differs from what the drive confirmed. Drives with torque off (the wheels) read nothing by SDO.
//
// Several clients (the devices on one bus: the gripper and the wheels) may share one master, so
// that one SYNC producer paces the bus; each runs in its turn between the received frames and
// the RPDOs.
#pragma once
#include <cstdint>

#include "hal/can.hpp"
#include "hal/drivers/canopen_nmt.hpp"
#include "hal/drivers/cia402.hpp"

namespace magpie::hal::canopen {

struct Cia402DriveDesc {
  std::uint8_t node;
  const char* name;
  double counts_per_unit;  // position counts per radian (or metre)
  bool torque = true;            // rated and max torque read by SDO, torque actual in TPDO3 when wanted
  bool torque_required = false;  // a torque error (not a timeout) faults the drive
};

struct Cia402Timing {
  std::uint32_t cycle_us = 10000;            // SYNC period
  std::uint32_t mode_timeout_us = 100000;    // first RPDO1 with mode 8 -> mode display 8
  std::uint32_t enable_timeout_us = 500000;  // mode shown -> Operation enabled
  int fault_resets = 3;                      // per walk
  std::uint32_t sdo_timeout_us = 50000;      // an SDO transfer's reply
  std::uint32_t sdo_retry_us = 1000000;      // after a timed-out transfer, before trying again
  int sdo_per_cycle = 2;                     // SDO requests started per SYNC cycle, all drives together
  std::uint32_t torque_fresh_syncs = 2;      // a torque reading is good for this many SYNCs
  std::uint32_t torque_missing_syncs = 5;    // TPDO3 valid but unheard this long: an error
};

class Cia402Master {
 public:
  static constexpr int kMaxDrives = 8;
  enum class Phase : std::uint8_t { waiting, set_mode, enabling, enabled, faulted, failed };
  static const char* phase_name(Phase p);
  // The drive's SDO client: one expedited transfer at a time.
  struct SdoTransfer {
    bool busy = false;
    bool upload = false;
    std::uint16_t index = 0;
    std::uint8_t subindex = 0;
    std::uint32_t value = 0;  // download: what was written
    std::uint64_t sent_us = 0;
  };
  struct Drive {
    Cia402DriveDesc desc{};
    Phase phase = Phase::waiting;
    bool status_heard = false;  // a TPDO1 since attach or enable()
    bool actual_heard = false;  // a TPDO2 since attach or enable()
    bool silent = false;
    std::uint16_t statusword = 0;
    PowerState state = PowerState::not_ready;
    std::int8_t mode = kModeNone;  // modes of operation display (TPDO1)
    std::int32_t position = 0;     // position actual [counts]
    std::int32_t velocity = 0;     // velocity actual [counts/s]
    std::int32_t target = 0;       // last target sent [counts]
    std::uint16_t controlword = 0;
    std::uint16_t emcy_code = 0;
    std::uint32_t emcy_count = 0;
    std::uint32_t faults = 0;   // times it left Operation enabled or failed its bring-up
    int resets = 0;
    std::uint64_t phase_since_us = 0;
    bool fault_new = false;     // to report once (take_new_fault)
    Error error{};              // why it faulted or failed (code none otherwise)
    // Joint torque.
    std::uint32_t rated_torque_mnm = 0;  // 0x6076 as read (0: not yet)
    std::uint16_t max_torque = 0;        // 0x6072 [per thousand of rated] as read or written
    bool max_known = false;              // max_torque read or confirmed written
    bool want_torque = false;            // TPDO3 wanted valid (the client's call)
    bool max_wanted = false;             // the client set a max torque to write
    std::uint16_t max_torque_wanted = 0; // [per thousand of rated]
    bool tpdo3_valid = false;            // the drive confirmed TPDO3 valid
    std::uint64_t tpdo3_since_sync = 0;  // SYNC count when it was made valid
    std::int16_t torque = 0;             // last good torque actual [per thousand of rated]
    std::uint64_t torque_sync = 0;       // SYNC count at the last good reading (0: none good now)
    std::uint64_t torque_heard_sync = 0; // SYNC count at the last TPDO3, good or not
    bool torque_failing = false;         // a reading's error since the last good reading
    bool sdo_failing = false;            // a transfer's error since the last one that succeeded
    std::uint32_t torque_readings = 0, torque_dropped = 0;
    bool torque_final = false;           // an SDO abort: no more transfers until enable()
    std::uint64_t sdo_hold_until_us = 0; // after a timeout
    SdoTransfer sdo{};
    std::uint32_t sdo_aborts = 0, sdo_timeouts = 0;
    Error torque_error{};                // the last torque error (code none if none)
    bool torque_error_new = false;       // to report once (take_torque_error)
    bool pdo_heard() const { return status_heard && actual_heard; }
    bool torque_scaled() const { return rated_torque_mnm != 0 && max_known; }
    // The max torque the client asked for is the drive's now.
    bool max_torque_set() const { return max_wanted && max_known && max_torque == max_torque_wanted; }
  };
  // Runs between the received frames and the SYNC cycle's sends (the arm's set-points).
  using CycleClient = void (*)(void* ctx, std::uint64_t now_us);

  Status attach(CanBus& bus, const Cia402DriveDesc* drives, int count, const Cia402Timing& timing, std::uint64_t now_us);
  static constexpr int kMaxClients = 3;
  // Clients run in the order added; Err::pool_exhausted past kMaxClients.
  Status add_client(CycleClient fn, void* ctx);
  // One tick, after the bus delivered what it received: bring-up, silence, and when a SYNC
  // cycle is due the client's set-points, the RPDOs and the SYNC.
  void cycle(std::uint64_t now_us, const HeartbeatMonitor& nodes);
  // Walk every drive not enabled up again (after a fault, a failed bring-up, a silence).
  void enable(std::uint64_t now_us);
  void set_target(int i, double units);
  double position(int i) const { return drives_[i].position / drives_[i].desc.counts_per_unit; }
  double velocity(int i) const { return drives_[i].velocity / drives_[i].desc.counts_per_unit; }
  // Torque actual wanted in TPDO3 (the client's call, each cycle): of every drive, or of drive i.
  void want_torque(bool on) {
    for (int i = 0; i < count_; ++i) drives_[i].want_torque = on;
  }
  void want_torque(int i, bool on) { drives_[i].want_torque = on; }
  bool torque_wanted(int i) const { return drives_[i].want_torque; }
  // The max torque 0x6072 drive i should have [per thousand of rated], written by SDO download.
  void set_max_torque(int i, std::uint16_t permille) {
    drives_[i].max_wanted = true;
    drives_[i].max_torque_wanted = permille;
  }
  // Drive i's joint torque [N m] from a good reading of the last torque_fresh_syncs cycles.
  bool torque(int i, double& nm) const;
  // A drive whose torque error is new since the last call, once, or -1.
  int take_torque_error();
  bool all_enabled() const;
  // The first drive faulted, failed or silent, or -1.
  int first_fault() const;
  // A drive that faulted since the last call, once, or -1.
  int take_new_fault();
  int count() const { return count_; }
  const Drive& drive(int i) const { return drives_[i]; }
  const Cia402Timing& timing() const { return timing_; }
  std::uint32_t bad_frames() const { return bad_frames_; }      // malformed PDO/EMCY, bad statusword
  std::uint32_t unknown_frames() const { return unknown_; }     // well-formed, from a node not driven here
  std::uint32_t tx_dropped() const { return tx_dropped_; }
  std::uint64_t sync_count() const { return syncs_; }

 private:
  static void on_tpdo1(void* ctx, const CanFrame& f);
  static void on_tpdo2(void* ctx, const CanFrame& f);
  static void on_emcy(void* ctx, const CanFrame& f);
  static void on_tpdo3(void* ctx, const CanFrame& f);
  static void on_sdo_reply(void* ctx, const CanFrame& f);
  void torque_fail(Drive& d, bool final, const Error& why, bool transfer = false);
  void step_torque(Drive& d, std::uint64_t now_us);
  void sdo_start(Drive& d, bool upload, std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                 std::uint64_t now_us);
  Drive* find(std::uint8_t node);
  // The first drive with the flag raised (lowered again), or -1.
  int take_flag(bool Drive::*flag);
  // The drive a well-formed frame is from, or nullptr (counted: bad or unknown).
  Drive* from(bool well_formed, std::uint8_t node);
  void fail(Drive& d, Phase p, const Error& why);
  void step_drive(Drive& d, std::uint64_t now_us);
  void send(const CanFrame& f);

  CanBus* bus_ = nullptr;
  Drive drives_[kMaxDrives];
  int count_ = 0;
  Cia402Timing timing_;
  std::uint64_t next_sync_us_ = 0, now_us_ = 0, syncs_ = 0;
  std::uint32_t bad_frames_ = 0, unknown_ = 0, tx_dropped_ = 0;
  int sdo_started_ = 0;  // SDO requests started this cycle
  CycleClient clients_[kMaxClients] = {};
  void* client_ctx_[kMaxClients] = {};
  int client_count_ = 0;
};

}  // namespace magpie::hal::canopen
