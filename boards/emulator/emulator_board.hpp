// The in-process emulator board: simulated clock, emulated devices, storage under a folder.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/can_drives.hpp"
#include "boards/emulator/devices.hpp"
#include "boards/emulator/scene.hpp"
#include "boards/emulator/world.hpp"
#include "boards/emulator/world_render.hpp"
#include "hal/board.hpp"
#include "hal/drivers/can_arm.hpp"
#include "hal/drivers/can_gripper.hpp"
#include "hal/drivers/can_wheels.hpp"
#include "hal/drivers/memory_can.hpp"
#include "hal/drivers/posix_storage.hpp"

namespace magpie::emu {

// Faults injected from the scene file or the console; each shows in describe().
struct EmulatorFaults {
  long storage_cutoff_bytes = -1;  // PosixStorage has no getter: the board remembers it
  int can_silent_node = 0;         // for the CAN drives: the node that stops answering
  int drive_fault_node = 0;        // a CiA 402 joint drive held in Fault (EMCY 0x2310)
  int torque_fault_node = 0;       // a CiA 402 drive whose torque actual reads beyond its max
  int sdo_abort_node = 0;          // a CiA 402 drive whose SDO server aborts every request
};

struct EmulatorOptions {
  std::uint64_t seed = 1;
  bool realtime = false;
  std::string storage_root = "magpie-data";
  Stopwatch stopwatch = Stopwatch::counted;  // devices.hpp: reproducible unless asked for wall
  // The arm's motion travels over the drive bus: the firmware's CiA 402 master (hal::CanArm)
  // streams set-points to the emulated joint drives, whose motors move the emulated arm.
  // Off: the firmware commands the emulated arm through the HAL directly.
  bool can_arm = false;
  // The same for the gripper (its jaws' drive) and the wheels (theirs), on the base's bus.
  bool can_gripper = false;
  bool can_wheels = false;
};

// The arm over the CAN drives as the firmware sees it, plus the emulator's collision sense:
// the world's verdict that a link touches the desk or the object, which no drive reports.
class EmuCanArmView : public hal::Arm {
 public:
  EmuCanArmView(hal::CanArm& arm, const EmuArm& body) : arm_(arm), body_(body) {}
  const ArmModel& model() const override { return arm_.model(); }
  hal::ArmState state() const override {
    hal::ArmState s = arm_.state();
    s.collision = body_.state().collision;
    return s;
  }
  Status set_target(const JointVector& q) override { return arm_.set_target(q); }
  void stop() override { arm_.stop(); }

 private:
  hal::CanArm& arm_;
  const EmuArm& body_;
};

class EmulatorBoard : public hal::Board {
 public:
  explicit EmulatorBoard(const EmulatorOptions& opt);
  const hal::BoardDesc& desc() const override { return kEmulatorBoard; }
  hal::Clock& clock() override { return clock_; }
  hal::Camera& camera() override { return camera_; }
  hal::Arm& arm() override { return opt_.can_arm ? static_cast<hal::Arm&>(can_arm_view_) : arm_; }
  hal::Gripper& gripper() override {
    return opt_.can_gripper ? static_cast<hal::Gripper&>(can_gripper_) : gripper_;
  }
  hal::Wheels& wheels() override { return opt_.can_wheels ? static_cast<hal::Wheels&>(can_wheels_) : wheels_; }
  hal::Storage& storage() override { return storage_; }
  hal::CanBus* drive_bus(int bus) override {
    return bus >= 0 && bus < hal::kDriveBuses ? &can_link_[bus].a() : nullptr;
  }
  hal::canopen::Cia402Master* drive_master(int bus) override;
  void describe(char* out, std::size_t n) const override;

  // Emulator-only access for tests, faults and the world.
  EmuArm& emu_arm() { return arm_; }
  EmuGripper& emu_gripper() { return gripper_; }
  EmuWheels& emu_wheels() { return wheels_; }
  EmuCamera& emu_camera() { return camera_; }
  // The emulated drives on drive bus `bus` (0 the arm's, 1 the base's), and those of a node.
  EmuCanDrives& can_drives(int bus = 0) { return can_drives_[bus]; }
  EmuCanDrives& can_drives_of(int node);
  // The drives' end of drive bus `bus` (tests put frames on the bus there as a drive would).
  hal::MemoryCanEnd& drives_end(int bus) { return can_link_[bus].b(); }
  hal::CanArm& can_arm() { return can_arm_; }
  hal::CanGripper& can_gripper() { return can_gripper_; }
  hal::CanWheels& can_wheels() { return can_wheels_; }
  bool arm_over_can() const { return opt_.can_arm; }
  bool gripper_over_can() const { return opt_.can_gripper; }
  bool wheels_over_can() const { return opt_.can_wheels; }
  SimClock& sim_clock() { return clock_; }
  hal::PosixStorage& posix_storage() { return storage_; }
  std::uint64_t seed() const { return opt_.seed; }
  World& world() { return world_; }
  const World& world() const { return world_; }

  // Replaces the world by `scene`: object, room, robot start pose and the scene's faults.
  Status load_scene(const Scene& scene);
  // Faults: the scene's set applied at load; the console injects and clears the same ones.
  void apply_faults(const SceneFaults& f);
  void clear_faults();
  void set_storage_cutoff(long bytes);
  void set_can_silent_node(int node) { faults_.can_silent_node = node; }
  void set_drive_fault_node(int node) { faults_.drive_fault_node = node; }
  void set_torque_fault_node(int node) { faults_.torque_fault_node = node; }
  void set_sdo_abort_node(int node) { faults_.sdo_abort_node = node; }
  const EmulatorFaults& faults() const { return faults_; }
  // Whether the scene's site map reached storage at the last load_scene().
  const Status& site_write() const { return site_write_; }
  // Fault list for `status` and `fault list` ("none" when nothing is injected).
  void describe_faults(char* out, std::size_t n) const;

 private:
  static void on_step(void* ctx, std::uint64_t now_us, double dt);
  static bool on_render(void* ctx, std::uint8_t* rgb, std::uint32_t frame_seq);
  void step_physics(std::uint64_t now_us, double dt);

  EmulatorOptions opt_;
  SimClock clock_;
  std::vector<std::uint8_t> frame_buffer_;  // allocated once at construction
  EmuArm arm_;
  EmuGripper gripper_;
  EmuWheels wheels_;
  EmuCamera camera_;
  hal::PosixStorage storage_;
  World world_;
  std::unique_ptr<WorldRender> view_;  // built once; its buffers are reused every frame
  EmulatorFaults faults_;
  Status site_write_;
  // The drive buses (0 the arm's, 1 the base's): end a is the firmware's (drive_bus()), end b
  // the drives'.
  hal::MemoryCanLink can_link_[hal::kDriveBuses];
  EmuCanDrives can_drives_[hal::kDriveBuses];
  hal::CanArm can_arm_;
  // The base bus's master: the gripper's and the wheels' drives.
  hal::canopen::Cia402Master base_master_;
  hal::CanGripper can_gripper_;
  hal::CanWheels can_wheels_;
  EmuCanArmView can_arm_view_{can_arm_, arm_};
};

}  // namespace magpie::emu
