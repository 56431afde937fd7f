#include "algo/nav/potential_field.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::nav {
namespace {
double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

DriveCommand potential_field_step(const FloorMap& map, const FieldParams& p, const Pose2& pose, const Pose2& goal) {
  DriveCommand cmd;
  const Vec2 pos(pose.x, pose.y), to_goal = Vec2(goal.x, goal.y) - pos;
  const double dist = to_goal.norm();
  Vec2 away;
  cmd.clearance = map.clearance(pos, &away) - p.robot_radius;

  if (dist < p.goal_tolerance) {  // there: turn to the final heading
    const double e = wrap(goal.yaw - pose.yaw);
    if (std::abs(e) < p.yaw_tolerance) {
      cmd.arrived = true;
      return cmd;
    }
    cmd.w = std::clamp(2.0 * e, -p.max_yaw_rate, p.max_yaw_rate);
    return cmd;
  }

  Vec2 force = p.k_attract * to_goal / std::max(dist, 1e-9);
  const double c = cmd.clearance;
  if (c < p.influence) {
    const double cc = std::max(c, 0.02);
    const double mag = p.k_repulse * (1.0 / cc - 1.0 / p.influence) / (cc * cc) * 0.05;
    const Vec2 rep = mag * away;
    // Slide along the obstacle, on the side that turns towards the goal.
    Vec2 tangent(-away.y(), away.x());
    if (tangent.dot(to_goal) < 0) tangent = -tangent;
    force += rep + p.k_tangent * mag * tangent;
  }
  const double heading = std::atan2(force.y(), force.x());
  const double e = wrap(heading - pose.yaw);
  // Drive forward only when roughly facing the field; slow near the goal and near obstacles.
  double v = p.max_speed * std::max(0.0, std::cos(e));
  v *= std::min(1.0, dist / p.slow_radius);
  if (c < p.influence) v *= std::clamp(c / p.influence, 0.2, 1.0);
  cmd.v = std::max(v, 0.0);
  cmd.w = std::clamp(2.5 * e, -p.max_yaw_rate, p.max_yaw_rate);
  return cmd;
}

}  // namespace magpie::nav
