// The core console commands. Each handler validates everything before it changes anything,
// so a rejected line leaves the robot's state as it was.
#include <cmath>
#include <cstdio>
#include <cstring>

#include "firmware/firmware.hpp"
#include "hal/drivers/cia402_master.hpp"

namespace magpie::fw {
namespace {

Firmware& fw_of(void* ctx) { return *static_cast<Firmware*>(ctx); }

Status need_args(const Args& a, int lo, int hi, const char* usage) {
  if (a.n < lo || a.n > hi) return Error::make(Err::bad_argument, "usage: %s", usage);
  return {};
}

Status cmd_help(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "help"));
  fw_of(ctx).dispatcher().help(out);
  return {};
}

Status cmd_version(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "version"));
  out.summary("magpie %s board=%s", MAGPIE_VERSION, fw_of(ctx).board().desc().name);
  return {};
}

Status cmd_status(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "status"));
  Firmware& fw = fw_of(ctx);
  char board[400];
  fw.board().describe(board, sizeof board);
  out.line("board %s", board);
  char line[240];
  fw.status_line(line, sizeof line);
  out.summary("status %s", line);
  return {};
}

Status cmd_tasks(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 1, "tasks [reset]"));
  Scheduler& s = fw_of(ctx).scheduler();
  if (a.n == 1) {
    if (a[0] != "reset") return Error::make(Err::bad_argument, "usage: tasks [reset]");
    s.reset_stats();
    out.summary("tasks reset");
    return {};
  }
  out.line("tasks v1 name rate_hz budget_us prio runs overruns slips max_us mean_us");
  for (std::size_t i = 0; i < s.tasks().size(); ++i) {
    const TaskSpec& t = s.tasks()[i];
    const TaskStats& st = s.stats(i);
    out.line("task %s %u %u %u %u %u %u %u %u", t.name, t.rate_hz, t.budget_us, t.priority, st.runs, st.overruns,
             st.slips, st.max_us, st.mean_us());
  }
  out.summary("tasks %zu ticks=%llu tick_us=%u loop_max_us=%u long_ticks=%llu job_us=%llu", s.tasks().size(),
              static_cast<unsigned long long>(s.ticks()), s.tick_us(), s.loop_max_us(),
              static_cast<unsigned long long>(s.long_ticks()), static_cast<unsigned long long>(s.job_us()));
  return {};
}

Status cmd_mem(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "mem"));
  MemoryMap& m = fw_of(ctx).memory();
  out.line("mem v1 name used high_water capacity");
  for (int i = 0; i < m.count(); ++i) {
    const MemStats s = m.at(i).stats();
    out.line("pool %s %zu %zu %zu", s.name, s.used, s.high_water, s.capacity);
  }
  out.summary("mem %d frozen=%d total=%zu", m.count(), m.frozen() ? 1 : 0, m.total_bytes());
  return {};
}

Status cmd_can(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "can"));
  Firmware& fw = fw_of(ctx);
  if (fw.can_bus() == nullptr && !fw.has_drive_bus())
    return Error::make(Err::not_found, "no CAN bus: the board has no CAN drives and no console bus is attached");
  const std::uint64_t now = fw.board().clock().now_us();
  int silent = 0, count = 0;
  static const char* kBusNames[hal::kDriveBuses] = {"drives", "base_drives"};
  for (int b = 0; b < hal::kDriveBuses; ++b) {
    if (fw.drive_bus(b) == nullptr) continue;
    const hal::CanCounters c = fw.drive_bus(b)->counters();
    const auto& m = fw.drive_nodes(b);
    out.line("bus %s tx=%u rx=%u tx_dropped=%u rx_dropped=%u errors=%u unknown_heartbeats=%u", kBusNames[b], c.tx, c.rx,
             c.tx_dropped, c.rx_dropped, c.errors, m.unknown_heartbeats());
    for (int i = 0; i < m.count(); ++i) {
      const auto& n = m.node(i);
      silent += n.silent ? 1 : 0;
      const double ago_ms = n.heard ? static_cast<double>(now - n.last_us) * 1e-3 : -1.0;
      out.line("node %d %s state=%s heard=%d silent=%d beats=%u last_ms=%.0f silences=%u", n.desc.id, n.desc.name,
               n.heard ? hal::canopen::nmt_state_name(n.state) : "never", n.heard ? 1 : 0, n.silent ? 1 : 0, n.beats,
               ago_ms, n.silences);
    }
    count += m.count();
  }
  if (fw.can_bus() != nullptr) {
    const hal::CanCounters c = fw.can_bus()->counters();
    out.line("bus console transport=%s tx=%u rx=%u tx_dropped=%u rx_dropped=%u errors=%u", fw.can_transport(), c.tx,
             c.rx, c.tx_dropped, c.rx_dropped, c.errors);
  }
  out.summary("can nodes=%d silent=%d console=%s", count, silent, fw.can_bus() ? fw.can_transport() : "none");
  return {};
}

// One drive's line (and its torque error's), as `drives` prints them.
void drive_lines(const hal::canopen::Cia402Master& m, int i, Reply& out) {
  using Master = hal::canopen::Cia402Master;
  const Master::Drive& d = m.drive(i);
  // In two parts: glibc's printf takes a heap buffer for a format with this many fields.
  char head[224];
  int len = std::snprintf(head, sizeof head, "drive %d %s phase=%s state=%s sw=0x%04X cw=0x%04X mode=%d", d.desc.node,
                          d.desc.name, Master::phase_name(d.phase),
                          d.pdo_heard() ? hal::canopen::power_state_name(d.state) : "unheard", d.statusword,
                          d.controlword, d.mode);
  double nm = 0;
  const bool good = m.torque(i, nm);
  if (len > 0 && static_cast<std::size_t>(len) < sizeof head)
    std::snprintf(head + len, sizeof head - static_cast<std::size_t>(len),
                  " torque=%d (%s%.3f N m) rated_mNm=%u max=%u tpdo3=%d readings=%u", d.torque, good ? "" : "stale ",
                  d.torque * 1e-6 * d.rated_torque_mnm, d.rated_torque_mnm, d.max_torque, d.tpdo3_valid ? 1 : 0,
                  d.torque_readings);
  out.line("%s pos=%d (%.5f) vel=%d target=%d emcy=0x%04X emcys=%u faults=%u%s%s", head, d.position, m.position(i),
           d.velocity, d.target, d.emcy_code, d.emcy_count, d.faults, d.error.code != Err::ok ? " error=" : "",
           d.error.code != Err::ok ? d.error.text : "");
  if (d.torque_error.code != Err::ok)
    out.line("drive %d torque_error=%s dropped=%u sdo_aborts=%u sdo_timeouts=%u", d.desc.node, d.torque_error.text,
             d.torque_dropped, d.sdo_aborts, d.sdo_timeouts);
}

Status cmd_drives(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 1, "drives [enable]"));
  Firmware& fw = fw_of(ctx);
  hal::canopen::Cia402Master* masters[hal::kDriveBuses] = {};
  int n_masters = 0;
  for (int b = 0; b < hal::kDriveBuses; ++b)
    if (hal::canopen::Cia402Master* m = fw.board().drive_master(b); m != nullptr) masters[n_masters++] = m;
  if (n_masters == 0)
    return Error::make(Err::not_found, "no CiA 402 drives: the board moves its arm, gripper and wheels without the drive bus");
  using Master = hal::canopen::Cia402Master;
  if (a.n == 1) {
    if (a[0] != "enable") return Error::make(Err::bad_argument, "usage: drives [enable]");
    for (int k = 0; k < n_masters; ++k) masters[k]->enable(fw.board().clock().now_us());
    out.summary("drives enable requested: faulted and failed drives walk to operation_enabled again");
    return {};
  }
  int count = 0, enabled = 0, faulted = 0;
  std::uint32_t bad = 0, unknown = 0, dropped = 0;
  for (int k = 0; k < n_masters; ++k) {
    const Master& m = *masters[k];
    for (int i = 0; i < m.count(); ++i) {
      const Master::Drive& d = m.drive(i);
      enabled += d.phase == Master::Phase::enabled ? 1 : 0;
      faulted += (d.phase == Master::Phase::faulted || d.phase == Master::Phase::failed) ? 1 : 0;
      drive_lines(m, i, out);
    }
    count += m.count();
    bad += m.bad_frames();
    unknown += m.unknown_frames();
    dropped += m.tx_dropped();
  }
  out.summary("drives %d enabled=%d faulted=%d cycle_ms=%u syncs=%llu bad_frames=%u unknown_frames=%u tx_dropped=%u",
              count, enabled, faulted, masters[0]->timing().cycle_us / 1000,
              static_cast<unsigned long long>(masters[0]->sync_count()), bad, unknown, dropped);
  return {};
}

Status cmd_time(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "time"));
  Firmware& fw = fw_of(ctx);
  out.summary("time t_us=%llu ticks=%llu", static_cast<unsigned long long>(fw.board().clock().now_us()),
              static_cast<unsigned long long>(fw.scheduler().ticks()));
  return {};
}

Status cmd_estop(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "estop"));
  fw_of(ctx).emergency_stop("command");
  out.summary("estop");
  return {};
}

Status cmd_resume(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "resume"));
  MAGPIE_TRY(fw_of(ctx).resume());
  out.summary("resume");
  return {};
}

Status cmd_arm(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = fw_of(ctx);
  hal::Arm& arm = fw.board().arm();
  if (a.n == 0) {
    const hal::ArmState s = arm.state();
    out.summary("arm q=%.4f,%.4f,%.4f,%.4f,%.4f,%.4f moving=%d fault=%d", s.q[0], s.q[1], s.q[2], s.q[3], s.q[4],
                s.q[5], s.moving ? 1 : 0, s.fault ? 1 : 0);
    return {};
  }
  JointVector q{};
  if (a.n == 1 && a[0] == "home") {
    q = fw.board().desc().arm_home;
  } else {
    MAGPIE_TRY(need_args(a, 6, 6, "arm | arm home | arm J1 J2 J3 J4 J5 J6 (rad)"));
    static const char* kNames[] = {"J1", "J2", "J3", "J4", "J5", "J6"};
    for (int i = 0; i < kArmJoints; ++i) {
      auto v = parse_double(a[i], kNames[i]);
      if (!v) return v.error();
      q[i] = *v;
    }
  }
  if (fw.estopped()) return Error::make(Err::estopped, "emergency stop active (send ~ or resume)");
  MAGPIE_TRY(arm.set_target(q));
  out.summary("arm target=%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", q[0], q[1], q[2], q[3], q[4], q[5]);
  return {};
}

Status cmd_gripper(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = fw_of(ctx);
  hal::Gripper& g = fw.board().gripper();
  const GripperModel& m = g.model();
  if (a.n == 0) {
    const hal::GripperState s = g.state();
    out.summary("gripper width=%.1fmm force=%.1f,%.1fN contact=%d,%d", s.width * 1000, s.force[0], s.force[1],
                s.contact[0] ? 1 : 0, s.contact[1] ? 1 : 0);
    return {};
  }
  double width = 0, force = m.max_force;
  const std::string_view verb = a[0];
  if (verb == "open") {
    MAGPIE_TRY(need_args(a, 1, 1, "gripper open"));
    width = m.max_opening;
    force = 0;
  } else if (verb == "close") {
    MAGPIE_TRY(need_args(a, 1, 2, "gripper close [FORCE_N]"));
    if (a.n == 2) {
      auto f = parse_double(a[1], "force");
      if (!f) return f.error();
      force = *f;
    }
  } else if (verb == "width") {
    MAGPIE_TRY(need_args(a, 2, 3, "gripper width MM [FORCE_N]"));
    auto w = parse_double(a[1], "width");
    if (!w) return w.error();
    width = *w / 1000.0;
    if (a.n == 3) {
      auto f = parse_double(a[2], "force");
      if (!f) return f.error();
      force = *f;
    }
  } else {
    return Error::make(Err::bad_argument, "usage: gripper [open | close [FORCE_N] | width MM [FORCE_N]]");
  }
  if (fw.estopped()) return Error::make(Err::estopped, "emergency stop active (send ~ or resume)");
  MAGPIE_TRY(g.command(width, force));
  out.summary("gripper target=%.1fmm force=%.1fN", width * 1000, force);
  return {};
}

Status cmd_base(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = fw_of(ctx);
  if (a.n == 0) {
    const hal::Odometry o = fw.board().wheels().odometry();
    out.summary("base pose=%.4f,%.4f,%.4f v=%.3f w=%.3f dist=%.3f bumper=%d", o.pose.x, o.pose.y, o.pose.yaw, o.v,
                o.w, o.distance, o.bumper ? 1 : 0);
    return {};
  }
  if (a.n == 1 && a[0] == "stop") {
    MAGPIE_TRY(fw.board().wheels().set_velocity(0, 0));
    out.summary("base stopped");
    return {};
  }
  MAGPIE_TRY(need_args(a, 2, 3, "base | base stop | base V_MPS W_RADPS [SECONDS]"));
  auto v = parse_double(a[0], "v");
  if (!v) return v.error();
  auto w = parse_double(a[1], "w");
  if (!w) return w.error();
  double secs = 1.0;
  if (a.n == 3) {
    auto s = parse_double(a[2], "seconds");
    if (!s) return s.error();
    secs = *s;
  }
  MAGPIE_TRY(fw.command_base(*v, *w, secs));
  out.summary("base v=%.3f w=%.3f for %.3fs", *v, *w, secs);
  return {};
}

Status cmd_reset(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 0, 0, "reset"));
  Firmware& fw = fw_of(ctx);
  fw.board().arm().stop();
  (void)fw.board().wheels().set_velocity(0, 0);
  fw.scheduler().reset_stats();
  MAGPIE_TRY(fw.resume());
  out.summary("reset");
  return {};
}

Status cmd_job(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = fw_of(ctx);
  ChecksumJob& job = fw.checksum_job();
  if (a.n == 0) {
    const BackgroundJob* j = fw.scheduler().job();
    if (j) {
      out.summary("job running=%s", j->name());
    } else {
      out.summary("job idle last=checksum crc=%08x slices=%u", job.crc(), job.slices());
    }
    return {};
  }
  MAGPIE_TRY(need_args(a, 1, 2, "job | job checksum [KIB]"));
  if (a[0] != "checksum") return Error::make(Err::bad_argument, "usage: job | job checksum [KIB]");
  auto arena = fw.memory().arena("job");
  if (!arena) return arena.error();
  long kib = static_cast<long>((*arena)->capacity() / 1024);
  if (a.n == 2) {
    auto k = parse_long(a[1], "KIB", 1, kib);
    if (!k) return k.error();
    kib = *k;
  }
  if (fw.job_running()) return Error::make(Err::busy, "job '%s' is still running", fw.scheduler().job()->name());
  (*arena)->reset();
  auto buf = (*arena)->alloc_array<std::uint8_t>(static_cast<std::size_t>(kib) * 1024);
  if (!buf) return buf.error();
  job.start(*buf, true);
  MAGPIE_TRY(fw.start_job(&job));
  out.summary("job started=checksum bytes=%zu", buf->size());
  return {};
}

Status cmd_telem(void* ctx, const Args& a, Reply& out, Pending&) {
  MAGPIE_TRY(need_args(a, 1, 2, "telem off | telem on [HZ]"));
  Firmware& fw = fw_of(ctx);
  if (a[0] == "off" && a.n == 1) {
    fw.set_telemetry(0);
    out.summary("telem off");
    return {};
  }
  if (a[0] != "on") return Error::make(Err::bad_argument, "usage: telem off | telem on [HZ]");
  long hz = 2;
  if (a.n == 2) {
    auto h = parse_long(a[1], "HZ", 1, 20);
    if (!h) return h.error();
    hz = *h;
  }
  fw.set_telemetry(static_cast<std::uint32_t>(hz));
  out.summary("telem on %ldHz", hz);
  return {};
}

// `wait` holds its reply until a condition holds (or it times out), so scripts can sequence.
bool poll_wait(void* ctx, Reply& out, Status& st) {
  Firmware& fw = fw_of(ctx);
  WaitState& w = fw.wait_state();
  hal::Board& b = fw.board();
  const std::uint64_t now = b.clock().now_us();
  bool done = false;
  switch (w.kind) {
    case WaitState::Kind::time: done = now >= w.until_us; break;
    case WaitState::Kind::arm: done = !b.arm().state().moving; break;
    case WaitState::Kind::gripper: done = !b.gripper().state().moving; break;
    case WaitState::Kind::base: done = std::abs(b.wheels().odometry().v) < 1e-4 && std::abs(b.wheels().odometry().w) < 1e-4; break;
    case WaitState::Kind::job: done = !fw.job_running(); break;
    case WaitState::Kind::none: done = true; break;
  }
  if (done) {
    out.summary("wait done t=%.3f", static_cast<double>(now) * 1e-6);
    w.kind = WaitState::Kind::none;
    st = Status();
    return true;
  }
  if (now >= w.timeout_us) {
    w.kind = WaitState::Kind::none;
    st = Error::make(Err::timeout, "wait timed out at t=%.3f", static_cast<double>(now) * 1e-6);
    return true;
  }
  return false;
}

Status cmd_wait(void* ctx, const Args& a, Reply&, Pending& later) {
  MAGPIE_TRY(need_args(a, 1, 2, "wait SECONDS | wait arm|gripper|base|job [TIMEOUT_S]"));
  Firmware& fw = fw_of(ctx);
  const std::uint64_t now = fw.board().clock().now_us();
  WaitState w;
  double timeout = 60;
  if (a.n == 2) {
    auto t = parse_double(a[1], "timeout");
    if (!t) return t.error();
    if (!(*t > 0 && *t <= 3600)) return Error::make(Err::out_of_range, "timeout outside (0, 3600] s");
    timeout = *t;
  }
  const std::string_view what = a[0];
  if (what == "arm") w.kind = WaitState::Kind::arm;
  else if (what == "gripper") w.kind = WaitState::Kind::gripper;
  else if (what == "base") w.kind = WaitState::Kind::base;
  else if (what == "job") w.kind = WaitState::Kind::job;
  else {
    auto s = parse_double(what, "seconds");
    if (!s) return s.error();
    if (!(*s >= 0 && *s <= 3600)) return Error::make(Err::out_of_range, "wait %.3f s outside [0, 3600]", *s);
    w.kind = WaitState::Kind::time;
    w.until_us = now + static_cast<std::uint64_t>(*s * 1e6);
    timeout = *s + 1;
  }
  w.timeout_us = now + static_cast<std::uint64_t>(timeout * 1e6);
  fw.wait_state() = w;
  later = Pending{&poll_wait, ctx};
  return {};
}

constexpr Command kCore[] = {
    {"help", "help", "list every command", &cmd_help},
    {"version", "version", "firmware version and board", &cmd_version},
    {"status", "status", "one status line (same fields as '?')", &cmd_status},
    {"tasks", "tasks [reset]", "scheduler: per task runs, overruns, slips, max/mean us", &cmd_tasks},
    {"mem", "mem", "arenas: used / high-water / capacity bytes", &cmd_mem},
    {"time", "time", "board time and tick count", &cmd_time},
    {"can", "can", "CAN: the drives' heartbeats and both buses' frame counters", &cmd_can},
    {"drives", "drives [enable]", "CiA 402 drives: state, mode, position, faults; enable walks faulted ones up again", &cmd_drives},
    {"estop", "estop", "emergency stop: arm and base halt, motion refused", &cmd_estop},
    {"resume", "resume", "clear an emergency stop", &cmd_resume},
    {"arm", "arm [home | J1 .. J6]", "show joints, or move to a target (rad)", &cmd_arm},
    {"gripper", "gripper [open|close [N]|width MM [N]]", "show, or command the jaws", &cmd_gripper},
    {"base", "base [stop | V W [SECONDS]]", "show odometry, or drive (m/s, rad/s)", &cmd_base},
    {"reset", "reset", "stop motion, clear estop and task statistics", &cmd_reset},
    {"job", "job [checksum [KIB]]", "background job status, or start a checksum job", &cmd_job},
    {"telem", "telem off | on [HZ]", "stream '# telem' status lines", &cmd_telem},
    {"wait", "wait SECONDS | arm|gripper|base|job [T]", "hold the reply until time passes or motion ends", &cmd_wait},
};

}  // namespace

std::span<const Command> core_commands() { return kCore; }

}  // namespace magpie::fw
