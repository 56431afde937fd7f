// The board: its constexpr description and the devices it wires to the HAL.
#pragma once
#include <cstddef>
#include <cstdint>

#include "algo/core/robot_model.hpp"
#include "hal/arm.hpp"
#include "hal/camera.hpp"
#include "hal/clock.hpp"
#include "hal/gripper.hpp"
#include "hal/storage.hpp"
#include "hal/wheels.hpp"

namespace magpie::hal {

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

struct BoardDesc {
  const char* name;
  ArmModel arm;
  GripperModel gripper;
  CameraModel camera;
  BaseModel base;
  MemoryBudget memory;
  TimeBudget time;
  double voxel_size;  // grasp planning voxel edge [m]
  JointVector arm_home;  // folded over the base, camera looking ahead and down
  // Modeling: refine the camera poses the arm reports by bundle adjustment (`prior`), or take
  // them as given (`known`) where the arm-camera chain is calibrated better than the
  // refinement can recover from a one-sided capture.
  bool refine_camera_poses = true;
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
  // One line describing board-specific state (faults, world) for `status`.
  virtual void describe(char* out, std::size_t n) const = 0;
};

}  // namespace magpie::hal
