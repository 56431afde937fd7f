// The gripper's and the wheels' CiA 402 drives under one master on their bus (one SYNC producer
// paces it): the drive list from the board's node table (CanNodeDesc::gripper, ::wheel, ::bus),
// then each device a client of the master's cycle. A device given as nullptr stays off the bus
// (its node only beats; the board moves it through the HAL).
#pragma once
#include <cstdint>

#include "hal/board.hpp"
#include "hal/drivers/can_gripper.hpp"
#include "hal/drivers/can_wheels.hpp"
#include "hal/drivers/cia402_master.hpp"

namespace magpie::hal {

Status attach_base_drives(canopen::Cia402Master& master, CanBus& bus, const CanNodesDesc& nodes, int bus_index,
                          CanGripper* gripper, CanWheels* wheels, std::uint64_t now_us);

}  // namespace magpie::hal
