#include <catch2/catch.hpp>

#include <cmath>

#include "algo/nav/potential_field.hpp"

using namespace magpie;
using namespace magpie::nav;

namespace {

FloorMap room_with_obstacle() {
  FloorMap m;
  // A 6 x 4 m room centred on the origin, a 0.6 x 0.6 m box straight between start and goal.
  REQUIRE(m.add_wall({Vec2(-3, -2), Vec2(3, -2), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(3, -2), Vec2(3, 2), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(3, 2), Vec2(-3, 2), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(-3, 2), Vec2(-3, -2), 0.1}).ok());
  REQUIRE(m.add_rect({Vec2(0, 0.05), Vec2(0.3, 0.3), 0.3}).ok());
  return m;
}

struct Run {
  Pose2 end;
  double min_clearance = 1e9;
  bool arrived = false;
  double time = 0;
};

// Integrates the unicycle at 50 Hz as the mission task would command it.
Run drive(const FloorMap& map, Pose2 pose, const Pose2& goal, double max_time) {
  FieldParams p;
  Run r;
  const double dt = 0.02;
  for (double t = 0; t < max_time; t += dt) {
    const DriveCommand c = potential_field_step(map, p, pose, goal);
    r.min_clearance = std::min(r.min_clearance, c.clearance);
    if (c.arrived) {
      r.arrived = true;
      r.time = t;
      break;
    }
    pose.yaw += c.w * dt;
    pose.x += c.v * dt * std::cos(pose.yaw);
    pose.y += c.v * dt * std::sin(pose.yaw);
  }
  r.end = pose;
  return r;
}

}  // namespace

TEST_CASE("floor map distances: outside, inside and along a yawed box and a thick wall") {
  Rect r{Vec2(1, 1), Vec2(0.5, 0.25), 0.0};
  Vec2 away;
  CHECK(distance_to_rect(r, Vec2(2.0, 1.0), &away) == Approx(0.5));
  CHECK(away.x() == Approx(1.0));
  CHECK(distance_to_rect(r, Vec2(1.0, 1.1), &away) == Approx(-0.15));
  CHECK(away.y() == Approx(1.0));
  Rect yawed{Vec2(0, 0), Vec2(0.5, 0.1), kPi / 2};
  CHECK(distance_to_rect(yawed, Vec2(0, 0.8), &away) == Approx(0.3));
  WallSegment w{Vec2(0, 0), Vec2(2, 0), 0.2};
  CHECK(distance_to_wall(w, Vec2(1, 0.5), &away) == Approx(0.4));
  CHECK(distance_to_wall(w, Vec2(3, 0), &away) == Approx(0.9));
  FloorMap full;
  for (std::size_t i = 0; i < kMaxRects; ++i) REQUIRE(full.add_rect({Vec2(i, 0), Vec2(0.1, 0.1), 0}).ok());
  auto over = full.add_rect({Vec2(0, 0), Vec2(0.1, 0.1), 0});
  CHECK(over.code() == Err::pool_exhausted);
  CHECK(full.add_rect({Vec2(0, 0), Vec2(0, 0.1), 0}).code() == Err::pool_exhausted);
}

TEST_CASE("potential field drives around an obstacle to the goal pose without touching anything") {
  const FloorMap map = room_with_obstacle();
  const Run r = drive(map, Pose2{-2.0, 0.0, 0.0}, Pose2{2.0, 0.0, kPi / 2}, 60.0);
  REQUIRE(r.arrived);
  CHECK(std::hypot(r.end.x - 2.0, r.end.y) < 0.05);
  CHECK(std::abs(std::remainder(r.end.yaw - kPi / 2, 2 * kPi)) < 0.05);
  CHECK(r.min_clearance > 0.0);  // the footprint never touched the box or a wall
  CHECK(r.time < 30.0);
}

TEST_CASE("potential field reaches goals in every direction from the room's corners") {
  const FloorMap map = room_with_obstacle();
  const Pose2 starts[] = {{-2.3, -1.3, 0.5}, {2.3, 1.3, -2.0}, {-2.3, 1.3, -1.0}, {2.3, -1.3, 3.0}};
  const Pose2 goals[] = {{1.5, 1.0, 0.0}, {-1.5, -1.0, kPi}, {1.6, -1.2, 0.0}, {-1.6, 1.2, 1.0}};
  for (int i = 0; i < 4; ++i) {
    INFO("case " << i);
    const Run r = drive(map, starts[i], goals[i], 90.0);
    CHECK(r.arrived);
    CHECK(r.min_clearance > 0.0);
  }
}
