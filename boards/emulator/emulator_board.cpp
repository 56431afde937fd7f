#include "boards/emulator/emulator_board.hpp"

#include <cstdio>
#include <cstring>

#include "hal/drivers/can_base.hpp"

namespace magpie::emu {

EmulatorBoard::EmulatorBoard(const EmulatorOptions& opt)
    : opt_(opt),
      frame_buffer_(static_cast<std::size_t>(kEmulatorBoard.camera.width) * kEmulatorBoard.camera.height * 3),
      arm_(kEmulatorBoard.arm),
      gripper_(kEmulatorBoard.gripper),
      wheels_(kEmulatorBoard.base, opt.seed),
      camera_(kEmulatorBoard.camera, frame_buffer_.data(), clock_),
      storage_(opt.storage_root),
      world_(kEmulatorBoard),
      view_(std::make_unique<WorldRender>(kEmulatorBoard.camera)),
      can_arm_(kEmulatorBoard.arm),
      can_gripper_(kEmulatorBoard.gripper),
      can_wheels_(kEmulatorBoard.base) {
  arm_.reset(kEmulatorBoard.arm_home);
  arm_.seed_torque_noise(opt.seed * 1000003u + 0x7a75u);
  camera_.set_renderer(&EmulatorBoard::on_render, this);
  clock_.set_stepper(&EmulatorBoard::on_step, this);
  // The board's own node table: a failure is a bug in it, and the drives then stay off the bus
  // (the firmware names every node silent).
  // With the arm over CAN its joints are the drives' motors, and the firmware's end of the bus
  // carries a CiA 402 master (a failure is again a bug in the table: the arm then reports a
  // fault and refuses every move).
  // Likewise the gripper's and the wheels' on the base's bus, under one master.
  arm_.set_servo_mode(opt.can_arm);
  wheels_.set_servo_mode(opt.can_wheels);
  const hal::CanNodesDesc& nodes = kEmulatorBoard.can_nodes;
  (void)can_drives_[0].attach(can_link_[0].b(), nodes, 0, opt.can_arm ? &arm_ : nullptr);
  (void)can_drives_[1].attach(can_link_[1].b(), nodes, 1, nullptr, opt.can_gripper ? &gripper_ : nullptr,
                              opt.can_wheels ? &wheels_ : nullptr);
  if (opt.can_arm) (void)can_arm_.attach(can_link_[0].a(), nodes, 0);
  if (opt.can_gripper || opt.can_wheels)
    (void)hal::attach_base_drives(base_master_, can_link_[1].a(), nodes, 1, opt.can_gripper ? &can_gripper_ : nullptr,
                                  opt.can_wheels ? &can_wheels_ : nullptr, 0);
  clock_.set_realtime(opt.realtime);
  clock_.set_stopwatch(opt.stopwatch);
  // The built-in default scene needs no external data; a failure here is a bug in it, and
  // the world then stays empty (describe() says so) rather than aborting the board.
  (void)load_scene(default_scene());
}

Status EmulatorBoard::load_scene(const Scene& scene) {
  MAGPIE_TRY(world_.load(scene));
  MAGPIE_TRY(view_->load(world_));
  wheels_.reset(scene.robot_start);
  can_wheels_.reset(scene.robot_start);  // the odometry's origin, as the base's own
  clear_faults();
  // The robot is given the environment map: written where the firmware reads it at start,
  // before the scene's own faults (a storage cut-off) apply. A failed write does not stop the
  // world: the mission then reports the missing site map by name.
  const std::string site = site_to_json(scene);
  site_write_ = storage_.write_atomic("site.json", site.data(), site.size());
  apply_faults(scene.faults);
  return {};
}

void EmulatorBoard::apply_faults(const SceneFaults& f) {
  if (f.camera_drop_every) camera_.set_drop_every(f.camera_drop_every);
  if (f.camera_black) camera_.set_black(true);
  if (f.joint_freeze > 0) arm_.set_frozen_joint(f.joint_freeze - 1);
  if (f.arm_fault) arm_.set_fault(true);
  if (f.grasp_slip_after_s > 0) world_.set_grasp_slip_after(f.grasp_slip_after_s);
  if (f.storage_cutoff_bytes >= 0) set_storage_cutoff(f.storage_cutoff_bytes);
  if (f.can_silent_node > 0) faults_.can_silent_node = f.can_silent_node;
}

void EmulatorBoard::clear_faults() {
  camera_.set_drop_every(0);
  camera_.set_black(false);
  arm_.set_frozen_joint(-1);
  arm_.set_fault(false);
  world_.set_grasp_slip_after(0);
  set_storage_cutoff(-1);
  faults_.can_silent_node = 0;
  faults_.drive_fault_node = 0;
  faults_.torque_fault_node = 0;
  faults_.sdo_abort_node = 0;
}

hal::canopen::Cia402Master* EmulatorBoard::drive_master(int bus) {
  if (bus == 0) return opt_.can_arm ? &can_arm_.master() : nullptr;
  if (bus == 1) return opt_.can_gripper || opt_.can_wheels ? &base_master_ : nullptr;
  return nullptr;
}

EmuCanDrives& EmulatorBoard::can_drives_of(int node) {
  for (const hal::CanNodeDesc& n : kEmulatorBoard.can_nodes.nodes)
    if (n.id == node && n.name != nullptr) return can_drives_[n.bus];
  return can_drives_[0];
}

void EmulatorBoard::set_storage_cutoff(long bytes) {
  storage_.set_cutoff(bytes);
  faults_.storage_cutoff_bytes = bytes;
}

bool EmulatorBoard::on_render(void* ctx, std::uint8_t* rgb, std::uint32_t frame_seq) {
  auto* b = static_cast<EmulatorBoard*>(ctx);
  if (!b->world_.loaded()) return false;
  // The camera sees from where the arm really is on the base's TRUE pose (not odometry).
  const Pose3 cam = b->world_.camera_to_world(b->arm_.state().q, b->wheels_.true_pose());
  // Noise from the run's seed, the scene's seed and the frame's sequence number only: the
  // same run gives the same pixels however fast the host is (board time would not).
  const std::uint64_t seed = (b->opt_.seed * 1000003u + b->world_.scene().seed) * 1000033u + frame_seq;
  return b->view_->render(b->world_, cam, rgb, seed);
}

void EmulatorBoard::on_step(void* ctx, std::uint64_t now_us, double dt) {
  static_cast<EmulatorBoard*>(ctx)->step_physics(now_us, dt);
}

void EmulatorBoard::step_physics(std::uint64_t now_us, double dt) {
  for (EmuCanDrives& d : can_drives_) {
    d.set_silent(faults_.can_silent_node);
    d.set_drive_fault(faults_.drive_fault_node);
    d.set_torque_fault(faults_.torque_fault_node);
    d.set_sdo_abort(faults_.sdo_abort_node);
    d.step(now_us);
  }
  arm_.step(dt);
  world_.step(dt, arm_, gripper_, wheels_.true_pose());
  arm_.set_torque(world_.holding_torques(arm_.state().q, wheels_.true_pose()));
  if (world_.loaded()) {
    wheels_.step(dt, [this](double x, double y) { return world_.base_blocked(x, y); });
  } else {
    wheels_.step(dt, [](double, double) { return false; });
  }
}

void EmulatorBoard::describe_faults(char* out, std::size_t n) const {
  std::size_t len = 0;
  out[0] = '\0';
  auto add = [&](const char* fmt, auto... args) {
    if (len >= n) return;
    const int w = std::snprintf(out + len, n - len, fmt, args...);
    if (w > 0) len += static_cast<std::size_t>(w);
  };
  if (camera_.drop_every()) add("%scamera_drop:%u", len ? "," : "", camera_.drop_every());
  if (camera_.black()) add("%scamera_black", len ? "," : "");
  if (arm_.frozen_joint() >= 0) add("%sjoint_freeze:%d", len ? "," : "", arm_.frozen_joint() + 1);
  if (arm_.state().fault) add("%sarm_fault", len ? "," : "");
  if (world_.grasp_slip_after() > 0) add("%sgrasp_slip:%.1fs", len ? "," : "", world_.grasp_slip_after());
  if (faults_.storage_cutoff_bytes >= 0) add("%sstorage_cutoff:%ld", len ? "," : "", faults_.storage_cutoff_bytes);
  if (faults_.can_silent_node > 0) add("%scan_silent:%d", len ? "," : "", faults_.can_silent_node);
  if (faults_.drive_fault_node > 0) add("%sdrive_fault:%d", len ? "," : "", faults_.drive_fault_node);
  if (faults_.torque_fault_node > 0) add("%storque_fault:%d", len ? "," : "", faults_.torque_fault_node);
  if (faults_.sdo_abort_node > 0) add("%ssdo_abort:%d", len ? "," : "", faults_.sdo_abort_node);
  if (len == 0) std::snprintf(out, n, "none");
}

void EmulatorBoard::describe(char* out, std::size_t n) const {
  char faults[120];
  describe_faults(faults, sizeof faults);
  const Pose2& p = wheels_.true_pose();
  std::snprintf(out, n, "camera=%s faults=%s object=%s arm_collision=%s true_base=%.3f,%.3f,%.3f", camera_.status_text(),
                faults, world_.loaded() ? object_state_name(world_.object_state()) : "no_world", world_.collision_what(),
                p.x, p.y, p.yaw);
}

}  // namespace magpie::emu
