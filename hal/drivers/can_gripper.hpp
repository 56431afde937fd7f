// The gripper over its CiA 402 drive on CAN (hal::Gripper): the jaws' opening is the drive's
// position (cyclic synchronous position, counts per metre of opening), the squeeze its force:
// the command's force is the drive's max torque 0x6072 (per thousand of its rated force 0x6076,
// mN: for a linear drive CiA 402's torque objects are force), written by SDO download, and the
// force actual is its torque actual 0x6077 in TPDO3, valid from the start. The firmware makes the
// set-point line (at the gripper's speed) and streams it from the task that runs the base bus;
// the line starts only once the drive has confirmed the command's force limit, so the jaws never
// close under a limit they were not given. Squeezing, the set-point runs on past the pads to the
// commanded opening (the drive is force-limited there); a new command that opens starts the line
// from where the jaws are. Each pad's contact is in the statusword's
// manufacturer-specific bits 14 and 15. The drive needs its force (Cia402DriveDesc::
// torque_required): an SDO abort or a force actual beyond its limit faults it like an EMCY.
#pragma once
#include <cstdint>

#include "hal/drivers/cia402_master.hpp"
#include "hal/gripper.hpp"

namespace magpie::hal {

class CanGripper : public Gripper {
 public:
  // In position within this of the target [m].
  static constexpr double kInPosition = 2e-5;
  explicit CanGripper(const GripperModel& m) : model_(m) {}
  // Drive `index` of `master` moves the jaws (attached by the caller); the gripper is a client
  // of the master's cycle.
  Status attach(canopen::Cia402Master& master, int index);
  bool attached() const { return master_ != nullptr; }

  const GripperModel& model() const override { return model_; }
  GripperState state() const override;
  Status command(double width, double force) override;
  // The force limit commanded [per thousand of the drive's rated force] (0 before it is read).
  std::uint16_t force_limit_permille() const;

 private:
  static void on_cycle(void* ctx, std::uint64_t now_us);
  void cycle();
  double actual() const;

  GripperModel model_;
  canopen::Cia402Master* master_ = nullptr;
  int index_ = 0;
  double target_ = 0, setpoint_ = 0, force_ = 0;
  bool restart_ = false;  // a new command: its line starts from the jaws' opening
  bool ready_ = false;    // enabled with its force limit confirmed at the last cycle
  double cycle_s_ = 0.01;
};

}  // namespace magpie::hal
