// A route for the base around the obstacles of the floor map, for goals the potential field
// cannot reach on its own (the far side of a desk: the field's attraction pulls straight into
// it). A shortest path over a grid of the map's free space, whose cells cost more the nearer
// they lie to an obstacle, is cut down to the few waypoints between which the base drives in
// a straight line with room to spare. The potential field then drives waypoint to waypoint.
#pragma once
#include <array>
#include <cstdint>
#include <span>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/nav/floor_map.hpp"

namespace magpie::nav {

struct RouteParams {
  double robot_radius = 0.30;  // footprint [m]
  double cell = 0.05;          // grid spacing [m]
  double margin = 0.04;        // least footprint clearance on the route [m]
  double prefer = 0.25;        // cells with less clearance than margin + prefer cost more [m]
  double search_pad = 1.5;     // the grid spans the start and goal plus this on every side [m]
};

struct RouteCell {
  float cost = 0;
  float clearance = 0;
  std::int32_t parent = -1;
  std::uint8_t state = 0;  // 0 unseen, 1 open, 2 closed
};

constexpr std::size_t kMaxRouteWaypoints = 16;

// Waypoints after the start; the last one is the goal.
struct Route {
  std::array<Vec2, kMaxRouteWaypoints> points{};
  int count = 0;
  double length = 0;  // along the waypoints [m]
};

// Grid cells the search needs for these end points (the caller provides them as scratch).
std::size_t route_cells(const Vec2& from, const Vec2& to, const RouteParams& p);

// Err::infeasible when no route keeps the margin, Err::pool_exhausted when `scratch` is short
// or the route needs more than kMaxRouteWaypoints.
Result<Route> plan_route(const FloorMap& map, const Vec2& from, const Vec2& to, const RouteParams& p,
                         std::span<RouteCell> scratch);

}  // namespace magpie::nav
