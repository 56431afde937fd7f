#include "boards/emulator/emulator_commands.hpp"

#include <cstdio>
#include <string>

#include "algo/image/png_io.hpp"

namespace magpie::emu {
namespace {

EmulatorBoard& board_of(void* ctx) { return static_cast<EmulatorConsole*>(ctx)->board(); }

Status cmd_fault(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  EmulatorBoard& b = board_of(ctx);
  const char* usage =
      "fault list | fault clear | fault inject camera_drop N | camera_black | joint_freeze J | arm_fault | "
      "storage_cutoff BYTES";
  if (a.n == 0 || a[0] == "list") {
    char d[200];
    b.describe(d, sizeof d);
    out.line("faults %s", d);
    out.summary("fault list");
    return {};
  }
  if (a[0] == "clear" && a.n == 1) {
    b.emu_camera().set_drop_every(0);
    b.emu_camera().set_black(false);
    b.emu_arm().set_frozen_joint(-1);
    b.emu_arm().set_fault(false);
    b.posix_storage().set_cutoff(-1);
    out.summary("fault cleared");
    return {};
  }
  if (a[0] != "inject" || a.n < 2) return Error::make(Err::bad_argument, "usage: %s", usage);
  const std::string_view what = a[1];
  if (what == "camera_drop" && a.n == 3) {
    auto n = fw::parse_long(a[2], "N", 1, 1000000);
    if (!n) return n.error();
    b.emu_camera().set_drop_every(static_cast<std::uint32_t>(*n));
  } else if (what == "camera_black" && a.n == 2) {
    b.emu_camera().set_black(true);
  } else if (what == "joint_freeze" && a.n == 3) {
    auto j = fw::parse_long(a[2], "J", 1, kArmJoints);
    if (!j) return j.error();
    b.emu_arm().set_frozen_joint(static_cast<int>(*j) - 1);
  } else if (what == "arm_fault" && a.n == 2) {
    b.emu_arm().set_fault(true);
  } else if (what == "storage_cutoff" && a.n == 3) {
    auto n = fw::parse_long(a[2], "BYTES", 0, 1L << 30);
    if (!n) return n.error();
    b.posix_storage().set_cutoff(*n);
  } else {
    return Error::make(Err::bad_argument, "usage: %s", usage);
  }
  out.summary("fault injected %.*s", static_cast<int>(what.size()), what.data());
  return {};
}

Status cmd_world(void* ctx, const fw::Args& a, fw::Reply& out, fw::Pending&) {
  if (a.n != 1 || a[0] != "status") return Error::make(Err::bad_argument, "usage: world status");
  EmulatorBoard& b = board_of(ctx);
  const Pose2& p = b.emu_wheels().true_pose();
  out.summary("world true_base=%.4f,%.4f,%.4f seed=%llu", p.x, p.y, p.yaw, static_cast<unsigned long long>(b.seed()));
  return {};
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
    {"fault", "fault list|clear|inject KIND [ARG]", "emulator: inject or clear device faults", &cmd_fault},
    {"world", "world status", "emulator: the true state of the world", &cmd_world},
    {"camera", "camera snapshot FILE.png", "save one wrist-camera frame under --out", &cmd_camera},
};

}  // namespace

Status EmulatorConsole::init(const cli::RunOptions&) { return {}; }

fw::CommandGroup EmulatorConsole::commands() { return fw::CommandGroup{kEmulatorCommands, this}; }

}  // namespace magpie::emu
