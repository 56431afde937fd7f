#include "algo/nav/route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::nav {
namespace {

struct Grid {
  Vec2 origin;
  int w = 0, h = 0;
  double cell = 0;
  Vec2 centre(int i) const { return origin + cell * Vec2(i % w + 0.5, i / w + 0.5); }
  int index_of(const Vec2& p) const {
    const int x = std::clamp(static_cast<int>((p.x() - origin.x()) / cell), 0, w - 1);
    const int y = std::clamp(static_cast<int>((p.y() - origin.y()) / cell), 0, h - 1);
    return y * w + x;
  }
};

Grid grid_for(const Vec2& from, const Vec2& to, const RouteParams& p) {
  Grid g;
  g.cell = p.cell;
  const Vec2 lo = from.cwiseMin(to) - Vec2::Constant(p.search_pad), hi = from.cwiseMax(to) + Vec2::Constant(p.search_pad);
  g.origin = lo;
  g.w = static_cast<int>(std::ceil((hi.x() - lo.x()) / p.cell));
  g.h = static_cast<int>(std::ceil((hi.y() - lo.y()) / p.cell));
  return g;
}

// The straight line a-b keeps the margin all along (sampled at a quarter cell).
bool line_clear(const FloorMap& map, const Vec2& a, const Vec2& b, double need, double step) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
  for (int k = 0; k <= n; ++k)
    if (map.clearance(a + (b - a) * (static_cast<double>(k) / n)) < need) return false;
  return true;
}

}  // namespace

std::size_t route_cells(const Vec2& from, const Vec2& to, const RouteParams& p) {
  if (!from.allFinite() || !to.allFinite() || p.cell <= 0) return 0;
  const Grid g = grid_for(from, to, p);
  return static_cast<std::size_t>(g.w) * static_cast<std::size_t>(g.h);
}

Result<Route> plan_route(const FloorMap& map, const Vec2& from, const Vec2& to, const RouteParams& p,
                         std::span<RouteCell> scratch) {
  if (!from.allFinite() || !to.allFinite() || p.cell <= 0)
    return Error::make(Err::bad_argument, "route: end points or cell size not valid");
  const Grid g = grid_for(from, to, p);
  const std::size_t n = static_cast<std::size_t>(g.w) * static_cast<std::size_t>(g.h);
  if (scratch.size() < n) return Error::make(Err::pool_exhausted, "route: %zu grid cells needed, %zu given", n, scratch.size());
  const double need = p.robot_radius + p.margin;
  for (std::size_t i = 0; i < n; ++i) {
    scratch[i] = RouteCell{};
    scratch[i].clearance = static_cast<float>(map.clearance(g.centre(static_cast<int>(i))));
  }
  const int start = g.index_of(from), goal = g.index_of(to);
  // The end points themselves may sit closer to an obstacle than the margin (a standoff by the
  // desk): their cells are let in whatever their clearance.
  auto passable = [&](int i) { return i == start || i == goal || scratch[static_cast<std::size_t>(i)].clearance >= need; };
  // Dijkstra with a linear scan for the cheapest open cell: a few thousand cells, run once per
  // route in a background job, so the simplest correct form.
  scratch[static_cast<std::size_t>(start)].state = 1;
  for (;;) {
    int best = -1;
    float best_cost = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < n; ++i)
      if (scratch[i].state == 1 && scratch[i].cost < best_cost) best = static_cast<int>(i), best_cost = scratch[i].cost;
    if (best < 0) return Error::make(Err::infeasible, "route: no way with %.2f m clearance from %.2f,%.2f to %.2f,%.2f", p.margin,
                                     from.x(), from.y(), to.x(), to.y());
    if (best == goal) break;
    RouteCell& c = scratch[static_cast<std::size_t>(best)];
    c.state = 2;
    const int bx = best % g.w, by = best / g.w;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = bx + dx, y = by + dy;
        if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= g.w || y >= g.h) continue;
        const int j = y * g.w + x;
        RouteCell& nb = scratch[static_cast<std::size_t>(j)];
        if (nb.state == 2 || !passable(j)) continue;
        // Length, weighted up to 4x where the footprint would pass within `prefer` of the margin.
        const double tight = std::clamp((need + p.prefer - nb.clearance) / p.prefer, 0.0, 1.0);
        const float cost = c.cost + static_cast<float>(g.cell * std::hypot(dx, dy) * (1.0 + 3.0 * tight));
        if (nb.state == 0 || cost < nb.cost) {
          nb.cost = cost;
          nb.parent = best;
          nb.state = 1;
        }
      }
  }
  // The grid path, goal to start, then cut to the waypoints the base can drive straight
  // between: from each kept point, the furthest later cell still in clear line of sight.
  std::array<int, 4096> path{};
  std::size_t len = 0;
  for (int i = goal; i >= 0 && len < path.size(); i = scratch[static_cast<std::size_t>(i)].parent) path[len++] = i;
  if (path[len - 1] != start) return Error::make(Err::pool_exhausted, "route: grid path longer than %zu cells", path.size());
  std::reverse(path.begin(), path.begin() + static_cast<long>(len));
  Route r;
  Vec2 at = from;
  std::size_t k = 0;
  while (k + 1 < len) {
    std::size_t next = k + 1;
    for (std::size_t m = len - 1; m > k + 1; --m) {
      const Vec2 q = m + 1 == len ? to : g.centre(path[m]);
      // Straight stretches keep half the preferred room, or what their own ends have if less
      // (a standoff by the desk).
      const double line_need = std::min({need + 0.5 * p.prefer, map.clearance(at), map.clearance(q)}) - 1e-3;
      if (line_clear(map, at, q, line_need, 0.25 * g.cell)) {
        next = m;
        break;
      }
    }
    const Vec2 q = next + 1 == len ? to : g.centre(path[next]);
    if (r.count >= static_cast<int>(kMaxRouteWaypoints))
      return Error::make(Err::pool_exhausted, "route: more than %zu waypoints", kMaxRouteWaypoints);
    r.points[static_cast<std::size_t>(r.count++)] = q;
    r.length += (q - at).norm();
    at = q;
    k = next;
  }
  if (r.count == 0) r.points[static_cast<std::size_t>(r.count++)] = to;
  return r;
}

}  // namespace magpie::nav
