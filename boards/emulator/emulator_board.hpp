// The in-process emulator board: simulated clock, emulated devices, storage under a folder.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/devices.hpp"
#include "hal/board.hpp"
#include "hal/drivers/posix_storage.hpp"

namespace magpie::emu {

struct EmulatorOptions {
  std::uint64_t seed = 1;
  bool realtime = false;
  std::string storage_root = "magpie-data";
};

class EmulatorBoard : public hal::Board {
 public:
  explicit EmulatorBoard(const EmulatorOptions& opt);
  const hal::BoardDesc& desc() const override { return kEmulatorBoard; }
  hal::Clock& clock() override { return clock_; }
  hal::Camera& camera() override { return camera_; }
  hal::Arm& arm() override { return arm_; }
  hal::Gripper& gripper() override { return gripper_; }
  hal::Wheels& wheels() override { return wheels_; }
  hal::Storage& storage() override { return storage_; }
  void describe(char* out, std::size_t n) const override;

  // Emulator-only access for tests, faults and the world.
  EmuArm& emu_arm() { return arm_; }
  EmuGripper& emu_gripper() { return gripper_; }
  EmuWheels& emu_wheels() { return wheels_; }
  EmuCamera& emu_camera() { return camera_; }
  SimClock& sim_clock() { return clock_; }
  hal::PosixStorage& posix_storage() { return storage_; }
  std::uint64_t seed() const { return opt_.seed; }

 private:
  static void on_step(void* ctx, std::uint64_t now_us, double dt);
  void step_physics(double dt);

  EmulatorOptions opt_;
  SimClock clock_;
  std::vector<std::uint8_t> frame_buffer_;  // allocated once at construction
  EmuArm arm_;
  EmuGripper gripper_;
  EmuWheels wheels_;
  EmuCamera camera_;
  hal::PosixStorage storage_;
};

}  // namespace magpie::emu
