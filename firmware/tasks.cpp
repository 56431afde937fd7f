// The one constant task table. Budgets are per run; they add up to well under the 5 ms tick
// so the background job (modeling, planning) gets the rest of every tick.
#include "firmware/firmware.hpp"

namespace magpie::fw {
namespace {

template <void (Firmware::*M)()>
void call(void* ctx) {
  (static_cast<Firmware*>(ctx)->*M)();
}

constexpr TaskSpec kTasks[] = {
    // name        rate_hz budget_us prio  body
    {"watchdog", 200, 30, 0, &call<&Firmware::task_watchdog>},
    {"servo", 200, 100, 1, &call<&Firmware::task_servo>},
    {"gripper", 100, 50, 2, &call<&Firmware::task_gripper>},
    {"odometry", 100, 50, 3, &call<&Firmware::task_odometry>},
    {"console", 100, 800, 4, &call<&Firmware::task_console>},
    {"telemetry", 20, 200, 5, &call<&Firmware::task_telemetry>},
    {"heartbeat", 1, 20, 6, &call<&Firmware::task_heartbeat>},
    // The mission executive: a state-machine step (IK, frames, models and plans are in its job).
    {"mission", 50, 300, 7, &call<&Firmware::task_mission>},
};

}  // namespace

std::span<const TaskSpec> firmware_task_table() { return kTasks; }

}  // namespace magpie::fw
