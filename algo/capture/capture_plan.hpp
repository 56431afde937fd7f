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
  // Above the horizontal through the centre. Measured on the modeling bench's full rings (134
  // views, bench_model_rendered --elevations): 15/35/60 covers the banana 66.4 -> 77.3 % and
  // the drill 68.7 -> 73.7, but the median distance grows on the boxes, cans and bottle (cracker
  // box 0.62 -> 0.90 mm, built-in can 0.58 -> 0.73) and the apple and the can lose coverage;
  // 25/40/60 and 25/45/65 lose accuracy the same way (soup can median 0.60 -> 0.69-0.79 mm).
  // Re-measured with keyframe-only births (134 views): 17.7 % of the power drill's surface
  // (lying on its side, 5.7 cm high) is seen by no frame of 25/40/55 at all, 14.7 points of it
  // facing down within 2.3 cm of the desk; a 10 degree ring (the lowest whose camera stays 8 cm
  // above the desk at the drill) halves that (9.8 %): 10/25/45 covers the drill 73.3 -> 76.6 %
  // (0.41 -> 0.60 mm median) but the apple 76.7 -> 64.3 (fewer triangles on it, though more
  // points on its lower half); 15/30/50: drill 76.6, apple 68.8; 20/35/55: apple 64.0.
  std::array<double, 3> elevations_deg{25, 40, 55};
  double half_arc_deg = 130;                       // azimuths within this of the base direction
  // Azimuth samples per elevation. The mission takes a stream: 33 on its near leg's 260
  // degrees, 8 degrees apart, so KLT carries the object's corners from frame to frame (11,
  // 26 degrees apart, lost nearly every track between frames).
  int per_ring = 11;
  double desk_clearance = 0.08;                    // camera and flange above the desk top [m]
  // The open fingers reach past the camera: their tips (flange frame: +-tip_half_span along
  // x, tip_reach along z) must stay above the desk top by half the clearance. 0: not checked.
  double tip_reach = 0;
  double tip_half_span = 0;
  int max_views = 32;  // at most kMaxViewpoints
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

constexpr int kMaxViewpoints = 100;

struct CapturePlan {
  std::array<Viewpoint, kMaxViewpoints> views{};
  int count = 0;
  int rejected_unreachable = 0;
  int rejected_desk = 0;
  int rejected_path = 0;  // clear themselves, but the move from the previous one is not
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
