#include "boards/emulator/emulator_board.hpp"

#include <cstdio>

namespace magpie::emu {

EmulatorBoard::EmulatorBoard(const EmulatorOptions& opt)
    : opt_(opt),
      frame_buffer_(static_cast<std::size_t>(kEmulatorBoard.camera.width) * kEmulatorBoard.camera.height * 3),
      arm_(kEmulatorBoard.arm),
      gripper_(kEmulatorBoard.gripper),
      wheels_(kEmulatorBoard.base, opt.seed),
      camera_(kEmulatorBoard.camera, frame_buffer_.data(), clock_),
      storage_(opt.storage_root) {
  arm_.reset(kEmulatorBoard.arm_home);
  clock_.set_stepper(&EmulatorBoard::on_step, this);
  clock_.set_realtime(opt.realtime);
}

void EmulatorBoard::on_step(void* ctx, std::uint64_t, double dt) { static_cast<EmulatorBoard*>(ctx)->step_physics(dt); }

void EmulatorBoard::step_physics(double dt) {
  arm_.step(dt);
  gripper_.step(dt, -1.0);
  wheels_.step(dt, [](double, double) { return false; });
}

void EmulatorBoard::describe(char* out, std::size_t n) const {
  const Pose2& p = wheels_.true_pose();
  std::snprintf(out, n, "camera=%s true_base=%.3f,%.3f,%.3f", camera_.status_text(), p.x, p.y, p.yaw);
}

}  // namespace magpie::emu
