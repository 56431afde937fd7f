// Navigation by an artificial potential field (as in the paper): the goal attracts, every
// obstacle within an influence distance repels the base's footprint circle; a tangential term
// slides along obstacles so the base does not stall in front of them. The field gives a
// heading; a unicycle controller turns it into (v, w) within the base's limits.
#pragma once
#include "algo/core/geometry.hpp"
#include "algo/nav/floor_map.hpp"

namespace magpie::nav {

struct FieldParams {
  double robot_radius = 0.30;  // footprint [m]
  double influence = 0.45;     // obstacles further than this (from the footprint) are ignored [m]
  double k_attract = 1.0;
  double k_repulse = 0.08;
  double k_tangent = 0.6;      // share of the repulsion turned into sliding along the obstacle
  double max_speed = 0.4;      // [m/s]
  double max_yaw_rate = 1.2;   // [rad/s]
  double slow_radius = 0.5;    // start slowing down this close to the goal [m]
  double goal_tolerance = 0.03;  // [m]
  double yaw_tolerance = 0.03;   // [rad]
};

struct DriveCommand {
  double v = 0, w = 0;
  bool arrived = false;
  double clearance = 0;  // footprint to nearest obstacle [m]
};

// One control step towards goal (x, y, and the final yaw once there).
DriveCommand potential_field_step(const FloorMap& map, const FieldParams& p, const Pose2& pose, const Pose2& goal);

}  // namespace magpie::nav
