#include "firmware/firmware.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "hal/drivers/cia402_master.hpp"

namespace magpie::fw {

Firmware::Firmware(hal::Board& board) : board_(board) {}

Status Firmware::init() {
  const hal::BoardDesc& d = board_.desc();
  MAGPIE_TRY(memory_.init(d.memory));
  MAGPIE_TRY(dispatcher_.add_group(CommandGroup{core_commands(), this}));
  MAGPIE_TRY(dispatcher_.add_group(CommandGroup{model_commands(), this}));
  MAGPIE_TRY(dispatcher_.add_group(CommandGroup{plan_commands(), this}));
  MAGPIE_TRY(dispatcher_.add_group(mission_.commands()));
  MAGPIE_TRY(scheduler_.init(firmware_task_table(), d.time.control_rate_hz, d.time.job_slice_us, board_.clock(), this));
  scheduler_.set_overrun_handler(&Firmware::on_overrun, this);
  for (int b = 0; b < hal::kDriveBuses; ++b) {
    hal::CanBus* bus = board_.drive_bus(b);
    if (bus == nullptr || d.can_nodes.count == 0) continue;
    MAGPIE_TRY(drive_nodes_[b].attach(*bus, d.can_nodes, board_.clock().now_us(), b));
    if (drive_nodes_[b].count() == 0) continue;
    drive_bus_[b] = bus;
    // Every drive to operational (CiA 301 NMT start, all nodes).
    MAGPIE_TRY(bus->send(hal::canopen::nmt_frame(hal::canopen::NmtCommand::start, 0)));
  }
  return {};
}

bool Firmware::has_drive_bus() const {
  for (const hal::CanBus* b : drive_bus_)
    if (b != nullptr) return true;
  return false;
}

Status Firmware::add_commands(const CommandGroup& group) {
  if (memory_.frozen()) return Error::make(Err::internal, "commands must be added before freeze");
  return dispatcher_.add_group(group);
}

Result<Console*> Firmware::attach_console(hal::SerialPort& port) {
  if (console_count_ >= kMaxConsoles)
    return Error::make(Err::pool_exhausted, "pool 'consoles' exhausted (%d)", kMaxConsoles);
  Console& c = consoles_[console_count_++].emplace(port, dispatcher_, RealtimeHandler{&Firmware::on_realtime, this});
  char banner[96];
  std::snprintf(banner, sizeof banner, "magpie %s board=%s (help lists commands)", MAGPIE_VERSION, board_.desc().name);
  c.banner(banner);
  return &c;
}

Status Firmware::attach_can(hal::CanBus& bus, const char* transport) {
  if (can_ != nullptr) return Error::make(Err::busy, "a CAN bus (%s) is already attached", can_transport_);
  can_ = &bus;
  can_transport_ = transport;
  return {};
}

void Firmware::emit(const char* fmt, ...) {
  char buf[256];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  for (int i = 0; i < console_count_; ++i) consoles_[i]->emit(buf);
}

bool Firmware::consoles_at_eof() const {
  for (int i = 0; i < console_count_; ++i)
    if (!consoles_[i]->at_eof()) return false;
  return console_count_ > 0;
}

bool Firmware::consoles_idle() const {
  for (int i = 0; i < console_count_; ++i)
    if (consoles_[i]->pending()) return false;
  return true;
}

void Firmware::emergency_stop(const char* why) {
  board_.arm().stop();
  (void)board_.wheels().set_velocity(0, 0);
  base_active_ = false;
  // The gripper keeps its grip: opening it on a stop would drop what it holds.
  if (!estop_) emit("alarm estop (%s)", why);
  estop_ = true;
}

Status Firmware::resume() {
  for (int b = 0; b < hal::kDriveBuses; ++b) {
    if (drive_bus_[b] == nullptr) continue;
    for (int i = 0; i < drive_nodes_[b].count(); ++i) {
      const auto& n = drive_nodes_[b].node(i);
      if (n.silent)
        return Error::make(Err::hardware, "CAN node %d (%s) silent: resume refused", n.desc.id, n.desc.name);
    }
  }
  if (estop_) emit("event resume");
  estop_ = false;
  return {};
}

Status Firmware::command_base(double v, double w, double seconds) {
  if (estop_) return Error::make(Err::estopped, "emergency stop active (send ~ or resume)");
  if (!(seconds > 0 && seconds <= 60)) return Error::make(Err::out_of_range, "duration %.3f s outside (0, 60]", seconds);
  MAGPIE_TRY(board_.wheels().set_velocity(v, w));
  base_until_us_ = board_.clock().now_us() + static_cast<std::uint64_t>(seconds * 1e6);
  base_active_ = (v != 0 || w != 0);
  return {};
}

Status Firmware::start_job(BackgroundJob* job) {
  if (scheduler_.job() != nullptr) return Error::make(Err::busy, "job '%s' is still running", scheduler_.job()->name());
  scheduler_.set_job(job);
  return {};
}

void Firmware::status_line(char* out, std::size_t n) {
  const hal::Odometry o = board_.wheels().odometry();
  const hal::ArmState a = board_.arm().state();
  const hal::GripperState g = board_.gripper().state();
  const char* arm = a.fault ? "fault" : (a.collision ? "collision" : (a.moving ? "moving" : "still"));
  const BackgroundJob* job = scheduler_.job();
  std::snprintf(out, n, "t=%.3f state=%s base=%.3f,%.3f,%.3f arm=%s grip=%.1f,%d job=%s",
                static_cast<double>(board_.clock().now_us()) * 1e-6, estop_ ? "estop" : "ready", o.pose.x, o.pose.y,
                o.pose.yaw, arm, g.width * 1000.0, (g.contact[0] && g.contact[1]) ? 1 : 0, job ? job->name() : "idle");
}

// ---- real-time bytes and overruns ----------------------------------------------------------
void Firmware::on_realtime(void* ctx, char c, Console& origin) {
  auto* fw = static_cast<Firmware*>(ctx);
  if (c == '!') {
    fw->emergency_stop("console");
  } else if (c == '~') {
    if (Status s = fw->resume(); !s) origin.emit(s.message());
  } else if (c == '?') {
    char line[256] = "status ";
    fw->status_line(line + 7, sizeof line - 7);
    origin.emit(line);
  }
}

void Firmware::on_overrun(void* ctx, const OverrunReport& r) {
  auto* fw = static_cast<Firmware*>(ctx);
  const auto tasks = fw->scheduler_.tasks();
  std::size_t idx = 0;
  while (idx < tasks.size() && tasks[idx].name != r.task) ++idx;
  const std::uint64_t now = fw->board_.clock().now_us();
  // At most one report per task per second of board time, so a slow task cannot flood.
  if (idx < tasks.size() && fw->last_overrun_report_us_[idx] != 0 && now - fw->last_overrun_report_us_[idx] < 1000000)
    return;
  if (idx < tasks.size()) fw->last_overrun_report_us_[idx] = now;
  fw->emit("overrun task=%s took=%uus allowed=%uus", r.task, r.measured_us, r.allowed_us);
}

// ---- tasks ---------------------------------------------------------------------------------
void Firmware::task_watchdog() {
  for (int b = 0; b < hal::kDriveBuses; ++b)
    if (drive_bus_[b] != nullptr) watch_drive_nodes(b);
  const hal::ArmState a = board_.arm().state();
  if (a.fault && !last_arm_fault_) emergency_stop("arm drive fault");
  if (a.collision && !estop_) emergency_stop("arm collision");
  last_arm_fault_ = a.fault;
}

// A drive the firmware cannot hear is one it cannot trust: a silent node stops everything.
// Received frames first, then the CiA 402 master's cycle (bring-up, set-points, SYNC), then
// what it queued goes out, so set-points computed from this tick's TPDOs leave this tick.
void Firmware::watch_drive_nodes(int bus) {
  // On the arm's bus 6 heartbeats every 100 ms, and per 10 ms CiA 402 cycle 12 TPDOs in (TPDO1
  // and TPDO2 of each joint drive, TPDO3 while still), 12 RPDOs and SYNC out, with room for a
  // console sharing the bus (10 frames each way per 10 ms) and EMCYs: a cycle's TPDOs are all in
  // before the master runs. The base's bus carries fewer (3 drives).
  constexpr int kFramesPerTick = 32;
  const std::uint64_t now = board_.clock().now_us();
  hal::canopen::HeartbeatMonitor& nodes = drive_nodes_[bus];
  hal::CanBus* link = drive_bus_[bus];
  nodes.set_now(now);
  link->run(0, kFramesPerTick);
  // A drive that (re)booted waits in pre-operational until the master starts it.
  while (auto i = nodes.take_needs_start())
    (void)link->send(hal::canopen::nmt_frame(hal::canopen::NmtCommand::start, nodes.node(*i).desc.id));
  if (auto c = nodes.check(now)) {
    const auto& n = nodes.node(c->index);
    if (c->silent) {
      char why[96];
      std::snprintf(why, sizeof why, "CAN node %d (%s) silent: no heartbeat for %u ms", n.desc.id, n.desc.name,
                    nodes.timeout_ms());
      emergency_stop(why);
      if (estop_) emit("alarm %s", why);  // also when already stopped: say which drive went
    } else {
      emit("event can node %d (%s) heard again state=%s", n.desc.id, n.desc.name, hal::canopen::nmt_state_name(n.state));
    }
  }
  if (hal::canopen::Cia402Master* m = board_.drive_master(bus); m != nullptr) {
    m->cycle(now, nodes);
    for (int i = m->take_new_fault(); i >= 0; i = m->take_new_fault()) {
      const char* why = m->drive(i).error.text;
      emergency_stop(why);
      emit("alarm %s", why);
    }
    // A joint drive's torque lost is no stop: the arm reports no torque until it comes again
    // (the gripper's force is needed: its errors faulted it above, but for a timeout).
    for (int i = m->take_torque_error(); i >= 0; i = m->take_torque_error())
      emit("event %s (%s)", m->drive(i).torque_error.text,
           m->drive(i).desc.torque_required ? "no force actual" : "no joint torque");
  }
  link->run(kFramesPerTick, 0);
}

void Firmware::task_servo() {
  // Dead-man on the base: a velocity command lasts only its duration.
  if (base_active_ && board_.clock().now_us() >= base_until_us_) {
    (void)board_.wheels().set_velocity(0, 0);
    base_active_ = false;
  }
}

void Firmware::task_gripper() {
  const hal::GripperState g = board_.gripper().state();
  const bool contact = g.contact[0] && g.contact[1];
  if (contact != last_contact_) {
    if (contact)
      emit("event grip contact width=%.1fmm", g.width * 1000.0);
    else
      emit("event grip released");
  }
  last_contact_ = contact;
}

void Firmware::task_odometry() {
  const hal::Odometry o = board_.wheels().odometry();
  if (o.bumper && !last_bumper_) {
    base_active_ = false;
    emit("event bumper at %.3f,%.3f", o.pose.x, o.pose.y);
  }
  last_bumper_ = o.bumper;
}

void Firmware::task_console() {
  // 10 frames each way per 10 ms: a long reply loads a 500 kbit/s bus to about a quarter.
  constexpr int kCanFramesPerTick = 10;
  // On a robot whose console shares the drives' bus the watchdog task already runs it.
  if (can_ != nullptr && can_ != drive_bus_[0] && can_ != drive_bus_[1]) can_->run(kCanFramesPerTick, kCanFramesPerTick);
  for (int i = 0; i < console_count_; ++i) consoles_[i]->poll();
}

void Firmware::task_telemetry() {
  if (telem_hz_ == 0) return;
  const std::uint64_t now = board_.clock().now_us();
  if (now < telem_next_us_) return;
  telem_next_us_ = now + 1000000u / telem_hz_;
  char line[240] = "telem ";
  status_line(line + 6, sizeof line - 6);
  emit("%s", line);
}

void Firmware::task_heartbeat() { ++heartbeats_; }

}  // namespace magpie::fw
