// Where the wrist camera looks from while the robot models an object: viewpoints on a partial
// hemisphere (rings at a few elevations) around the object, on the side facing the base,
// each looking at the object's centre, kept only if the arm reaches it by IK from the base
// pose the robot stands at and the camera and flange stay clear of the desk top. Neighbouring
// viewpoints are solved from each other's joints, so the arm sweeps the ring smoothly.
#pragma once
#include <array>
#include <cstddef>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::capture {

struct CaptureParams {
  double radius = 0.30;                           // camera to object centre [m]
  std::array<double, 3> elevations_deg{25, 40, 55};  // above the horizontal through the centre
  double half_arc_deg = 130;                       // azimuths within this of the base direction
  int per_ring = 11;                               // azimuth samples per elevation
  double desk_clearance = 0.08;                    // camera and flange above the desk top [m]
  // The open fingers reach past the camera: their tips (flange frame: +-tip_half_span along
  // x, tip_reach along z) must stay above the desk top by half the clearance. 0: not checked.
  double tip_reach = 0;
  double tip_half_span = 0;
  int max_views = 32;
  // A viewpoint whose joints lie further than this from the previous one's is dropped: the
  // arm would swing round (another IK branch) and sweep the hand through the desk on the way.
  // 0: not checked (the default: with it on, the ring loses half its views and the box gets
  // no grasp; the swing's path needs checking instead).
  double max_joint_step = 0;  // [rad]
};

struct Viewpoint {
  JointVector q{};
  Pose3 camera = Pose3::Identity();  // camera -> world (x right, y down, z forward)
};

constexpr std::size_t kMaxViewpoints = 32;

struct CapturePlan {
  std::array<Viewpoint, kMaxViewpoints> views{};
  int count = 0;
  int rejected_unreachable = 0;
  int rejected_desk = 0;
};

// Camera (x right, y down, z forward) at `eye` looking at `target`, image "up" towards +z.
Pose3 look_at(const Vec3& eye, const Vec3& target);

// The camera's pose on the flange (CameraModel mount) as a transform camera -> flange.
Pose3 camera_mount(const CameraModel& cam);

// Arm base frame in the world for a base pose on the floor.
Pose3 arm_base_pose(const ArmModel& arm, const Pose2& base);

// Viewpoints around `object` (world) for a robot standing at `base`; the arm starts from `seed`.
// Err::infeasible when fewer than 4 viewpoints are reachable (the message counts why).
Result<CapturePlan> plan_capture(const ArmModel& arm, const CameraModel& cam, const Pose2& base, const Vec3& object,
                                 double desk_top_z, const JointVector& seed, const CaptureParams& p = {});

}  // namespace magpie::capture
