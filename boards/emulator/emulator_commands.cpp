#include "boards/emulator/emulator_commands.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "algo/image/png_io.hpp"
#include "boards/emulator/scene.hpp"

namespace magpie::emu {
namespace {

EmulatorBoard& board_of(void* ctx) { return static_cast<EmulatorConsole*>(ctx)->board(); }

constexpr const char* kFaultUsage =
    "fault list | fault clear | fault inject camera_drop N | camera_black | joint_freeze J | arm_fault | "
    "grasp_slip SECONDS | storage_cutoff BYTES | can_silent NODE | drive_fault NODE | torque_fault NODE | sdo_abort NODE";

Status inject(EmulatorBoard& b, const fw::Args& a) {
  const std::string_view what = a[1];
  SceneFaults f;  // only the named member is set; apply_faults() adds it to what is active
  if (what == "camera_drop" && a.n == 3) {
    auto n = fw::parse_long(a[2], "N", 1, 1000000);
    if (!n) return n.error();
    f.camera_drop_every = static_cast<std::uint32_t>(*n);
  } else if (what == "camera_black" && a.n == 2) {
    f.camera_black = true;
  } else if (what == "joint_freeze" && a.n == 3) {
    auto j = fw::parse_long(a[2], "J", 1, kArmJoints);
    if (!j) return j.error();
    f.joint_freeze = static_cast<int>(*j);
  } else if (what == "arm_fault" && a.n == 2) {
    f.arm_fault = true;
  } else if (what == "grasp_slip" && a.n == 3) {
    auto s = fw::parse_double(a[2], "SECONDS");
    if (!s) return s.error();
    if (*s <= 0 || *s > 1e6) return Error::make(Err::out_of_range, "grasp_slip %g s outside (0, 1e6]", *s);
    f.grasp_slip_after_s = *s;
  } else if (what == "storage_cutoff" && a.n == 3) {
    auto n = fw::parse_long(a[2], "BYTES", 0, 1L << 30);
    if (!n) return n.error();
    f.storage_cutoff_bytes = *n;
  } else if (what == "can_silent" && a.n == 3) {
    auto n = fw::parse_long(a[2], "NODE", 1, 127);
    if (!n) return n.error();
    f.can_silent_node = static_cast<int>(*n);
  } else if ((what == "drive_fault" || what == "torque_fault" || what == "sdo_abort") && a.n == 3) {
    auto n = fw::parse_long(a[2], "NODE", 1, 127);
    if (!n) return n.error();
    const int node = static_cast<int>(*n);
    if (b.can_drives_of(node).servo_of(node) == nullptr)
      return Error::make(Err::not_found,
                         "%.*s: node %d is no CiA 402 drive on a bus (the devices run over CAN with --arm, --gripper, "
                         "--wheels or --drives can)",
                         static_cast<int>(what.size()), what.data(), node);
    if (what == "drive_fault") b.set_drive_fault_node(node);
    else if (what == "torque_fault") b.set_torque_fault_node(node);
    else b.set_sdo_abort_node(node);
  } else {
    return Error::make(Err::bad_argument, "usage: %s", kFaultUsage);
  }
  b.apply_faults(f);
  return {};
}

Status cmd_fault(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  EmulatorBoard& b = board_of(ctx);
  if (a.n == 0 || (a[0] == "list" && a.n == 1)) {
    char d[160];
    b.describe_faults(d, sizeof d);
    out.summary("faults %s", d);
    return {};
  }
  if (a[0] == "clear" && a.n == 1) {
    b.clear_faults();
    out.summary("fault cleared");
    return {};
  }
  if (a[0] != "inject" || a.n < 2) return Error::make(Err::bad_argument, "usage: %s", kFaultUsage);
  MAGPIE_TRY(inject(b, a));
  char d[160];
  b.describe_faults(d, sizeof d);
  out.summary("fault injected %.*s faults=%s", static_cast<int>(a[1].size()), a[1].data(), d);
  return {};
}

Status cmd_world(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  EmulatorBoard& b = board_of(ctx);
  const World& w = b.world();
  if (a.n == 2 && a[0] == "expect") {
    // The emulator's verdict from the TRUE world, for scripts: ok only if the object is in
    // the named state (e.g. with_person after a handover).
    if (!w.loaded()) return Error::make(Err::not_found, "no world loaded");
    const char* now = object_state_name(w.object_state());
    if (a[1] != now)
      return Error::make(Err::not_found, "world: object is %s, expected %.*s", now, static_cast<int>(a[1].size()), a[1].data());
    out.summary("world object=%s as expected", now);
    return {};
  }
  if (a.n != 1 || a[0] != "status") return Error::make(Err::bad_argument, "usage: world status | world expect STATE");
  if (!w.loaded()) return Error::make(Err::not_found, "no world loaded");
  char d[240];
  w.describe(d, sizeof d);
  out.line("world %s", d);
  const GraspVerdict& v = w.last_verdict();
  out.line("grasp width=%.4f areas_mm2=%.1f,%.1f axis_torque=%.4f torsion_capacity=%.4f margin=%.4f ratio=%.3f",
           v.width, v.pads[0].area * 1e6, v.pads[1].area * 1e6, v.axis_torque, v.torsion_capacity, v.torque_margin,
           v.load_ratio);
  const Pose2& p = b.emu_wheels().true_pose();
  const bool held = w.object_state() == ObjectState::held || w.object_state() == ObjectState::gripped;
  out.summary("world scene=%s object=%s held=%d true_base=%.4f,%.4f,%.4f seed=%llu", w.scene().name.c_str(),
              object_state_name(w.object_state()), held ? 1 : 0, p.x, p.y, p.yaw,
              static_cast<unsigned long long>(b.seed()));
  return {};
}

Status cmd_scene(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  EmulatorBoard& b = board_of(ctx);
  if (a.n == 1 && a[0] == "show") {
    if (!b.world().loaded()) return Error::make(Err::not_found, "no scene loaded");
    const std::string js = scene_to_json(b.world().scene());
    std::size_t start = 0;
    while (start < js.size()) {
      const std::size_t end = js.find('\n', start);
      const std::size_t stop = end == std::string::npos ? js.size() : end;
      if (stop > start) out.line("%.*s", static_cast<int>(stop - start), js.data() + start);
      start = stop + 1;
    }
    out.summary("scene %s", b.world().scene().name.c_str());
    return {};
  }
  if (a.n == 2 && a[0] == "load") {
    char path[256];
    MAGPIE_TRY(fw::copy_token(a[1], path, sizeof path, "FILE"));
    auto s = std::string_view(path) == "default" ? Result<Scene>(default_scene()) : load_scene(path);
    if (!s) return s.error();
    MAGPIE_TRY(b.load_scene(*s));
    out.summary("scene loaded %s object=%s mass=%.3f", s->name.c_str(), s->object.mesh.c_str(), b.world().object_mass());
    return {};
  }
  return Error::make(Err::bad_argument, "usage: scene load FILE|default | scene show");
}

Status cmd_camera(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  if (a.n != 2 || a[0] != "snapshot") return Error::make(Err::bad_argument, "usage: camera snapshot FILE.png");
  EmulatorBoard& b = board_of(ctx);
  char name[200];
  MAGPIE_TRY(fw::copy_token(a[1], name, sizeof name, "FILE"));
  auto f = b.camera().capture();
  if (!f) return f.error();
  const std::string path = b.posix_storage().root() + "/" + name;
  MAGPIE_TRY(img::write_png(path, f->rgb, f->width, f->height, 3));
  out.summary("camera snapshot=%s seq=%u blank=%d", name, f->seq, f->blank ? 1 : 0);
  return {};
}

constexpr fw::Command kEmulatorCommands[] = {
    {"fault", "fault list|clear|inject KIND [ARG]", "emulator: inject, list or clear device faults", &cmd_fault},
    {"world", "world status | expect STATE", "emulator: the true object pose, whether it is held, the true base pose", &cmd_world},
    {"scene", "scene load FILE|default | scene show", "emulator: load a scene file or print the current scene", &cmd_scene},
    {"camera", "camera snapshot FILE.png", "save one wrist-camera frame under --out", &cmd_camera},
};

}  // namespace

Status EmulatorConsole::init(const cli::RunOptions& opt) {
  if (opt.scene.empty()) return {};
  auto s = load_scene(opt.scene);
  if (!s) return s.error();
  return board_.load_scene(*s);
}

fw::CommandGroup EmulatorConsole::commands() { return fw::CommandGroup{kEmulatorCommands, this}; }

}  // namespace magpie::emu
