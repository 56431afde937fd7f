// The arm over its CiA 402 drives on CAN (hal::Arm): the firmware makes the joint-synchronous
// trapezoid itself (algo/core/joint_line.hpp, the same line the emulator's arm follows) and
// streams it as cyclic synchronous position set-points, one per joint each SYNC cycle, from the
// task that runs the drive bus (Firmware's watchdog task calls master().cycle()). The state is
// the drives' position and velocity actual values (TPDO2); stop() holds the last actual position; a drive in fault,
// failed in its bring-up or silent makes the arm faulted and set_target refuses with its reason.
// Joint torque (ArmState::tau, has_torque) is the drives' torque actual 0x6077 scaled by their
// rated torque 0x6076: the master asks for it in TPDO3 once the set-point line has ended (the arm
// standing still, when holding torques mean something) and stops it when the arm moves; the arm
// has torque only while all six drives gave a good reading in the last two SYNC cycles.
#pragma once
#include "algo/core/joint_line.hpp"
#include "hal/arm.hpp"
#include "hal/board.hpp"
#include "hal/drivers/cia402_master.hpp"

namespace magpie::hal {

class CanArm : public Arm {
 public:
  // In position once the line has ended and every joint is this close to its target [rad].
  static constexpr double kInPosition = 1e-4;
  explicit CanArm(const ArmModel& m) : model_(m) {}
  // The joint drives among the board's nodes (each of joints 1..6 exactly once).
  Status attach(CanBus& bus, const CanNodesDesc& nodes, std::uint64_t now_us);
  canopen::Cia402Master& master() { return master_; }
  const canopen::Cia402Master& master() const { return master_; }

  const ArmModel& model() const override { return model_; }
  ArmState state() const override;
  Status set_target(const JointVector& q) override;
  void stop() override;

 private:
  static void on_cycle(void* ctx, std::uint64_t now_us);
  void cycle();
  JointVector actual() const;

  ArmModel model_;
  canopen::Cia402Master master_;
  JointLine line_;
  JointVector setpoint_{}, target_{};
  bool pending_ = false;  // a target accepted while the drives were still coming up
  bool ready_ = false;    // every drive was enabled at the last cycle
  double cycle_s_ = 0.01;
};

}  // namespace magpie::hal
