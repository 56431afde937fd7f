#include "algo/nav/floor_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::nav {

Status FloorMap::add_wall(const WallSegment& w) {
  if (n_walls_ >= kMaxWalls) return Error::make(Err::pool_exhausted, "floor map: more than %zu walls", kMaxWalls);
  if (!(w.a.allFinite() && w.b.allFinite() && w.thickness >= 0))
    return Error::make(Err::bad_argument, "floor map: wall not finite");
  walls_[n_walls_++] = w;
  return {};
}

Status FloorMap::add_rect(const Rect& r) {
  if (n_rects_ >= kMaxRects) return Error::make(Err::pool_exhausted, "floor map: more than %zu boxes", kMaxRects);
  if (!(r.center.allFinite() && r.half.allFinite() && std::isfinite(r.yaw) && r.half.minCoeff() > 0))
    return Error::make(Err::bad_argument, "floor map: box not finite or empty");
  rects_[n_rects_++] = r;
  return {};
}

double distance_to_wall(const WallSegment& w, const Vec2& p, Vec2* away) {
  const Vec2 ab = w.b - w.a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - w.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  const Vec2 d = p - (w.a + t * ab);
  const double n = d.norm();
  if (away) *away = n > 1e-12 ? Vec2(d / n) : Vec2(-ab.y(), ab.x()).normalized();
  return n - 0.5 * w.thickness;
}

double distance_to_rect(const Rect& r, const Vec2& p, Vec2* away) {
  const double c = std::cos(r.yaw), s = std::sin(r.yaw);
  const Vec2 d = p - r.center;
  const Vec2 local(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  const Vec2 q = local.cwiseAbs() - r.half;
  double dist;
  Vec2 dir_local;
  if (q.x() > 0 || q.y() > 0) {  // outside
    const Vec2 out(std::max(q.x(), 0.0), std::max(q.y(), 0.0));
    dist = out.norm();
    dir_local = Vec2(std::copysign(out.x(), local.x()), std::copysign(out.y(), local.y())) / dist;
  } else {  // inside: the nearest face
    dist = std::max(q.x(), q.y());
    dir_local = q.x() > q.y() ? Vec2(std::copysign(1.0, local.x()), 0) : Vec2(0, std::copysign(1.0, local.y()));
  }
  if (away) *away = Vec2(c * dir_local.x() - s * dir_local.y(), s * dir_local.x() + c * dir_local.y());
  return dist;
}

double FloorMap::clearance(const Vec2& p, Vec2* away) const {
  double best = std::numeric_limits<double>::infinity();
  Vec2 dir = Vec2::Zero(), d;
  for (std::size_t i = 0; i < n_walls_; ++i) {
    const double v = distance_to_wall(walls_[i], p, &d);
    if (v < best) best = v, dir = d;
  }
  for (std::size_t i = 0; i < n_rects_; ++i) {
    const double v = distance_to_rect(rects_[i], p, &d);
    if (v < best) best = v, dir = d;
  }
  if (away) *away = dir;
  return best;
}

}  // namespace magpie::nav
