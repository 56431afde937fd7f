#include "hal/drivers/can_base.hpp"

namespace magpie::hal {

Status attach_base_drives(canopen::Cia402Master& master, CanBus& bus, const CanNodesDesc& nodes, int bus_index,
                          CanGripper* gripper, CanWheels* wheels, std::uint64_t now_us) {
  canopen::Cia402DriveDesc drives[canopen::Cia402Master::kMaxDrives] = {};
  int count = 0, grip = -1, wheel[2] = {-1, -1};
  for (int i = 0; i < nodes.count; ++i) {
    const CanNodeDesc& n = nodes.nodes[i];
    const bool is_grip = n.gripper && gripper != nullptr;
    const bool is_wheel = n.wheel >= 0 && wheels != nullptr;
    if (!is_grip && !is_wheel) continue;
    if (n.bus != bus_index)
      return Error::make(Err::config, "can base: node %d (%s) is on bus %d, not %d", n.id, n.name, n.bus, bus_index);
    if (count >= canopen::Cia402Master::kMaxDrives) return Error::make(Err::config, "can base: too many drives");
    if (is_wheel && (n.wheel > 1 || wheel[n.wheel] >= 0))
      return Error::make(Err::config, "can base: node %d (%s) turns wheel %d twice or out of 0..1", n.id, n.name, n.wheel);
    if (is_grip && grip >= 0) return Error::make(Err::config, "can base: node %d (%s) is a second gripper", n.id, n.name);
    canopen::Cia402DriveDesc d{n.id, n.name, n.counts_per_unit};
    if (is_grip) {
      d.torque_required = true;  // its force: the limit by SDO, the force actual in TPDO3
      grip = count;
    } else {
      d.torque = false;  // the wheels: position and velocity only
      wheel[n.wheel] = count;
    }
    drives[count++] = d;
  }
  if (gripper != nullptr && grip < 0) return Error::make(Err::config, "can base: no gripper drive listed");
  if (wheels != nullptr && (wheel[0] < 0 || wheel[1] < 0))
    return Error::make(Err::config, "can base: the left and right wheel drives must both be listed");
  if (nodes.sync_period_ms == 0) return Error::make(Err::config, "can base: SYNC period 0 ms");
  canopen::Cia402Timing t;
  t.cycle_us = nodes.sync_period_ms * 1000u;
  MAGPIE_TRY(master.attach(bus, drives, count, t, now_us));
  if (gripper != nullptr) MAGPIE_TRY(gripper->attach(master, grip));
  if (wheels != nullptr) MAGPIE_TRY(wheels->attach(master, wheel[0], wheel[1]));
  return {};
}

}  // namespace magpie::hal
