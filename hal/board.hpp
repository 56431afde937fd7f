// The board: its constexpr description and the devices it wires to the HAL.
#pragma once
#include <cstddef>
#include <cstdint>

#include "algo/core/robot_model.hpp"
#include "hal/arm.hpp"
#include "hal/camera.hpp"
#include "hal/can.hpp"
#include "hal/clock.hpp"
#include "hal/gripper.hpp"
#include "hal/storage.hpp"
#include "hal/wheels.hpp"

namespace magpie::hal {
namespace canopen {
class Cia402Master;
}

struct ArenaBudget {
  const char* name;
  std::size_t bytes;
};

struct MemoryBudget {
  ArenaBudget arenas[6];
  int arena_count;
};

struct TimeBudget {
  std::uint32_t control_rate_hz;  // tick rate of the cooperative loop
  std::uint32_t job_slice_us;     // max slice given to a background job per tick
};

// The drives on the board's CAN bus: CANopen node ids, what each drives, and the heartbeat
// they produce (CiA 301); the firmware consumes it and names a node that falls silent.
// The board's drive buses: 0 the arm's (joints 1-6, and a console over CAN may share it), 1
// the base's (wheels and gripper); README "Bus plan".
inline constexpr int kDriveBuses = 2;
struct CanNodeDesc {
  std::uint8_t id;  // 1..127
  const char* name;
  std::int8_t joint = -1;        // the arm joint (0..5) this CiA 402 drive moves, or -1
  double counts_per_unit = 0;    // its position counts per radian, or per metre of jaw opening
  std::int8_t wheel = -1;        // the base wheel (0 left, 1 right) this CiA 402 drive turns, or -1
  bool gripper = false;          // the CiA 402 drive of the gripper's jaws
  std::uint8_t bus = 0;          // the drive bus it is on (0..kDriveBuses-1)
};
struct CanNodesDesc {
  CanNodeDesc nodes[12];
  int count;                  // 0: the board has no CAN drives
  std::uint32_t heartbeat_ms;  // each node's producer time
  std::uint32_t timeout_ms;    // consumer time: silent longer than this is a fault
  std::uint32_t sync_period_ms = 10;  // CiA 402 cycle: SYNC, RPDOs and TPDOs once per period
};

struct BoardDesc {
  const char* name;
  ArmModel arm;
  GripperModel gripper;
  CameraModel camera;
  BaseModel base;
  MemoryBudget memory;
  TimeBudget time;
  double voxel_size;  // grasp planning voxel edge [m]
  // [m] How far the open hand keeps off the object's model on its way in to a grasp beyond what
  // the contacts need (grasp::PlannerParams::approach_margin, grasp::approach_opening, the
  // opening the mission opens the jaws to for the approach): for the model's surface error.
  double approach_margin = 0;
  JointVector arm_home;  // folded over the base, camera looking ahead and down
  // Modeling: refine the camera poses the arm reports by bundle adjustment (`prior`), or take
  // them as given (`known`) where the arm-camera chain is calibrated better than the
  // refinement can recover from a one-sided capture.
  bool refine_camera_poses = true;
  CanNodesDesc can_nodes = {};
};

class Board {
 public:
  virtual ~Board() = default;
  virtual const BoardDesc& desc() const = 0;
  virtual Clock& clock() = 0;
  virtual Camera& camera() = 0;
  virtual Arm& arm() = 0;
  virtual Gripper& gripper() = 0;
  virtual Wheels& wheels() = 0;
  virtual Storage& storage() = 0;
  // Drive bus `bus` (0..kDriveBuses-1), the one the nodes of desc().can_nodes with that bus
  // index are on (nullptr: none).
  virtual CanBus* drive_bus(int bus) { (void)bus; return nullptr; }
  // The CiA 402 master of the drives the board moves over that bus (nullptr: none); the
  // firmware runs its cycle from the task that runs the drive bus.
  virtual canopen::Cia402Master* drive_master(int bus) { (void)bus; return nullptr; }
  // One line describing board-specific state (faults, world) for `status`.
  virtual void describe(char* out, std::size_t n) const = 0;
};

}  // namespace magpie::hal
