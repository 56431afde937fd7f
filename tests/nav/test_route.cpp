#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "algo/nav/potential_field.hpp"
#include "algo/nav/route.hpp"

using namespace magpie;
using namespace magpie::nav;

namespace {

// The default scene's room and desk: a 6 x 5 m room, a 0.6 x 1.0 m desk at (1.2, 0).
FloorMap room_with_desk() {
  FloorMap m;
  REQUIRE(m.add_wall({Vec2(-2.5, -2.5), Vec2(3.5, -2.5), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(3.5, -2.5), Vec2(3.5, 2.5), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(3.5, 2.5), Vec2(-2.5, 2.5), 0.1}).ok());
  REQUIRE(m.add_wall({Vec2(-2.5, 2.5), Vec2(-2.5, -2.5), 0.1}).ok());
  REQUIRE(m.add_rect({Vec2(1.2, 0), Vec2(0.3, 0.5), 0}).ok());
  return m;
}

Result<Route> route(const FloorMap& m, const Vec2& a, const Vec2& b, const RouteParams& p = {}) {
  std::vector<RouteCell> scratch(route_cells(a, b, p));
  return plan_route(m, a, b, p, scratch);
}

double min_clearance_along(const FloorMap& m, Vec2 at, const Route& r) {
  double least = 1e9;
  for (int i = 0; i < r.count; ++i) {
    const Vec2 q = r.points[static_cast<std::size_t>(i)];
    for (int k = 0; k <= 200; ++k) least = std::min(least, m.clearance(at + (q - at) * (k / 200.0)));
    at = q;
  }
  return least;
}

}  // namespace

TEST_CASE("route: from the front of a desk to its far side, around it, with room to spare") {
  const FloorMap m = room_with_desk();
  const Vec2 near(0.56, 0), far(1.84, 0);
  auto r = route(m, near, far);
  REQUIRE(r.ok());
  REQUIRE(r->count >= 2);  // a straight line would cross the desk
  CHECK(r->count <= 6);
  CHECK((r->points[static_cast<std::size_t>(r->count - 1)] - far).norm() < 1e-9);
  // The footprint (0.30 m) never comes nearer the desk than the end points themselves do.
  const double ends = std::min(m.clearance(near), m.clearance(far));
  CHECK(min_clearance_along(m, near, *r) >= ends - 0.002);
  CHECK(r->length > (far - near).norm());
  CHECK(r->length < 3.5);  // round one end of the desk, not a tour of the room

  // Driven waypoint by waypoint by the potential field (as the mission does), the base gets
  // there without touching anything.
  FieldParams fp;
  Pose2 pose{near.x(), near.y(), 0};
  double least = 1e9;
  const double dt = 0.02;
  double t = 0;
  for (int w = 0; w < r->count; ++w) {
    const Vec2 q = r->points[static_cast<std::size_t>(w)];
    const bool last = w + 1 == r->count;
    const Pose2 goal{q.x(), q.y(), last ? kPi : std::atan2(q.y() - pose.y, q.x() - pose.x)};
    for (; t < 120; t += dt) {
      if (!last && std::hypot(pose.x - q.x(), pose.y - q.y()) < 0.08) break;
      fp.influence = last ? std::clamp(m.clearance(q) - fp.robot_radius - 0.01, 0.03, 0.45) : 0.45;
      const DriveCommand c = potential_field_step(m, fp, pose, goal);
      least = std::min(least, c.clearance);
      if (c.arrived) break;
      pose.yaw += c.w * dt;
      pose.x += c.v * dt * std::cos(pose.yaw);
      pose.y += c.v * dt * std::sin(pose.yaw);
    }
  }
  CHECK(std::hypot(pose.x - far.x(), pose.y - far.y()) < 0.03);
  CHECK(least > 0.0);
  CHECK(t < 60);
}

TEST_CASE("route: an enclosed goal is infeasible, short scratch and bad end points are refused") {
  FloorMap m = room_with_desk();
  // A pen of four boxes around (-1.5, 1.5) with no way in for a 0.3 m footprint.
  REQUIRE(m.add_rect({Vec2(-1.5, 2.0), Vec2(0.6, 0.05), 0}).ok());
  REQUIRE(m.add_rect({Vec2(-1.5, 1.0), Vec2(0.6, 0.05), 0}).ok());
  REQUIRE(m.add_rect({Vec2(-2.05, 1.5), Vec2(0.05, 0.6), 0}).ok());
  REQUIRE(m.add_rect({Vec2(-0.95, 1.5), Vec2(0.05, 0.6), 0}).ok());
  auto r = route(m, Vec2(0.5, -1.0), Vec2(-1.5, 1.5));
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == Err::infeasible);

  const RouteParams p;
  const Vec2 a(0.56, 0), b(1.84, 0);
  std::vector<RouteCell> small(route_cells(a, b, p) - 1);
  auto s = plan_route(m, a, b, p, small);
  REQUIRE_FALSE(s.ok());
  CHECK(s.error().code == Err::pool_exhausted);

  auto bad = route(m, Vec2(std::nan(""), 0), b);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == Err::bad_argument);
}
