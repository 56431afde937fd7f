// The environment map the robot is given: a 2D floor plan of walls (segments with thickness)
// and box obstacles (yawed rectangles, desks included). Fixed capacity, no heap.
#pragma once
#include <array>
#include <cstddef>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"

namespace magpie::nav {

struct WallSegment {
  Vec2 a, b;
  double thickness;
};

struct Rect {
  Vec2 center;
  Vec2 half;  // half sizes along the rectangle's own axes
  double yaw;
};

constexpr std::size_t kMaxWalls = 32;
constexpr std::size_t kMaxRects = 32;

class FloorMap {
 public:
  Status add_wall(const WallSegment& w);
  Status add_rect(const Rect& r);
  // Distance from point p to the nearest obstacle surface (negative inside), and the unit
  // direction pointing away from that obstacle.
  double clearance(const Vec2& p, Vec2* away = nullptr) const;
  std::size_t walls() const { return n_walls_; }
  std::size_t rects() const { return n_rects_; }
  const Rect& rect(std::size_t i) const { return rects_[i]; }
  const WallSegment& wall(std::size_t i) const { return walls_[i]; }

 private:
  std::array<WallSegment, kMaxWalls> walls_{};
  std::array<Rect, kMaxRects> rects_{};
  std::size_t n_walls_ = 0, n_rects_ = 0;
};

double distance_to_rect(const Rect& r, const Vec2& p, Vec2* away);
double distance_to_wall(const WallSegment& w, const Vec2& p, Vec2* away);

}  // namespace magpie::nav
