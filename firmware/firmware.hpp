// The firmware: memory map, scheduler with its task table, consoles and the command table,
// the background job slot, and the robot's top-level state (running / emergency stop).
// Init in stages (memory, commands, consoles, tasks), then freeze; after freeze the control
// tasks allocate nothing.
#pragma once
#include <cstdint>
#include <optional>

#include "firmware/checksum_job.hpp"
#include "firmware/console.hpp"
#include "firmware/memory.hpp"
#include "firmware/mission.hpp"
#include "firmware/model_job.hpp"
#include "firmware/plan_job.hpp"
#include "firmware/scheduler.hpp"
#include "hal/board.hpp"
#include "hal/can.hpp"
#include "hal/drivers/canopen_nmt.hpp"

namespace magpie::fw {

constexpr int kMaxConsoles = 3;

// A timed wait the console holds a reply for (`wait`).
struct WaitState {
  enum class Kind { none, time, arm, gripper, base, job } kind = Kind::none;
  std::uint64_t until_us = 0;
  std::uint64_t timeout_us = 0;
};

class Firmware {
 public:
  explicit Firmware(hal::Board& board);

  // Stages before freeze.
  Status init();
  Status add_commands(const CommandGroup& group);
  Result<Console*> attach_console(hal::SerialPort& port);
  // The robot's CAN bus (one): the console task runs it, a bounded number of frames each way
  // per tick, before it polls the consoles (so a console over CAN sees its bytes at once).
  Status attach_can(hal::CanBus& bus, const char* transport);
  void freeze() { memory_.freeze(); }

  // The loop: one scheduler tick (tasks, job slice, wait for the next tick).
  void tick() { scheduler_.tick(); }

  // State
  hal::Board& board() { return board_; }
  Scheduler& scheduler() { return scheduler_; }
  MemoryMap& memory() { return memory_; }
  const Dispatcher& dispatcher() const { return dispatcher_; }
  bool estopped() const { return estop_; }
  void emergency_stop(const char* why);
  // Clears an emergency stop; refused while a drive on the CAN bus is silent.
  Status resume();
  // Broadcast an unsolicited "# ..." line to every console.
  void emit(const char* fmt, ...) __attribute__((format(printf, 2, 3)));
  void status_line(char* out, std::size_t n);
  bool consoles_at_eof() const;
  bool consoles_idle() const;

  // Motion helpers shared by commands and later the mission (they honour estop).
  Status command_base(double v, double w, double seconds);
  Status start_job(BackgroundJob* job);
  ChecksumJob& checksum_job() { return checksum_; }
  ModelingJob& modeling() { return modeling_; }
  PlanningJob& planning() { return planning_; }
  WaitState& wait_state() { return wait_; }
  hal::CanBus* can_bus() const { return can_; }
  // The board's drives on its drive bus `bus` (nullptr: the board has none there) and their
  // heartbeats.
  hal::CanBus* drive_bus(int bus) const { return drive_bus_[bus]; }
  const hal::canopen::HeartbeatMonitor& drive_nodes(int bus) const { return drive_nodes_[bus]; }
  bool has_drive_bus() const;
  const char* can_transport() const { return can_transport_; }
  bool job_running() const { return scheduler_.job() != nullptr; }
  void set_telemetry(std::uint32_t hz) { telem_hz_ = hz; }

  // Task bodies (the constant task table in tasks.cpp points at these).
  void task_watchdog();
  void task_servo();
  void task_gripper();
  void task_odometry();
  void task_console();
  void task_telemetry();
  void task_heartbeat();
  void task_mission() { mission_.tick(); }
  Mission& mission() { return mission_; }

 private:
  static void on_realtime(void* ctx, char c, Console& origin);
  static void on_overrun(void* ctx, const OverrunReport& r);
  void watch_drive_nodes(int bus);

  hal::Board& board_;
  MemoryMap memory_;
  Scheduler scheduler_;
  Dispatcher dispatcher_;
  std::optional<Console> consoles_[kMaxConsoles];
  int console_count_ = 0;
  hal::CanBus* can_ = nullptr;
  hal::CanBus* drive_bus_[hal::kDriveBuses] = {};
  hal::canopen::HeartbeatMonitor drive_nodes_[hal::kDriveBuses];
  const char* can_transport_ = "";
  ChecksumJob checksum_;
  ModelingJob modeling_{memory_};
  PlanningJob planning_{board_, memory_};
  WaitState wait_;
  bool estop_ = false;
  std::uint64_t base_until_us_ = 0;
  bool base_active_ = false;
  bool last_contact_ = false;
  bool last_bumper_ = false;
  bool last_arm_fault_ = false;
  std::uint32_t telem_hz_ = 0;
  std::uint64_t telem_next_us_ = 0;
  std::uint64_t last_overrun_report_us_[kMaxTasks] = {};
  std::uint64_t heartbeats_ = 0;
  Mission mission_{*this};  // last: it refers to the board and the memory map above
};

// The constant task table and the core command table.
std::span<const TaskSpec> firmware_task_table();
std::span<const Command> core_commands();

}  // namespace magpie::fw
