// Clipping a triangle against axis-aligned boxes (Sutherland-Hodgman, fixed storage): the
// exact mesh tests of the gripper and arm contact physics are built on it.
#pragma once
#include <algorithm>
#include <array>

#include "algo/core/geometry.hpp"

namespace magpie::emu {

struct AxisBox {
  Vec3 lo, hi;
};

// A convex polygon of at most 12 vertices (a triangle clipped by 6 planes has at most 9).
struct ClipPoly {
  std::array<Vec3, 12> p;
  int n = 0;
};

// Keeps the part with sign * (x[axis] - value) >= 0.
inline void clip_plane(ClipPoly& poly, int axis, double value, double sign) {
  if (poly.n == 0) return;
  ClipPoly out;
  for (int i = 0; i < poly.n; ++i) {
    const Vec3& a = poly.p[i];
    const Vec3& b = poly.p[(i + 1) % poly.n];
    const double da = sign * (a[axis] - value), db = sign * (b[axis] - value);
    if (da >= 0 && out.n < 12) out.p[out.n++] = a;
    if ((da >= 0) != (db >= 0) && out.n < 12) out.p[out.n++] = a + (b - a) * (da / (da - db));
  }
  poly = out;
}

inline bool triangle_bounds_overlap(const Vec3& a, const Vec3& b, const Vec3& c, const AxisBox& box) {
  for (int k = 0; k < 3; ++k) {
    const double lo = std::min({a[k], b[k], c[k]}), hi = std::max({a[k], b[k], c[k]});
    if (hi < box.lo[k] || lo > box.hi[k]) return false;
  }
  return true;
}

// The part of triangle abc inside the box; n < 3 means they do not overlap.
inline ClipPoly clip_triangle(const Vec3& a, const Vec3& b, const Vec3& c, const AxisBox& box) {
  ClipPoly poly;
  if (!triangle_bounds_overlap(a, b, c, box)) return poly;
  poly.p[0] = a;
  poly.p[1] = b;
  poly.p[2] = c;
  poly.n = 3;
  for (int k = 0; k < 3 && poly.n >= 3; ++k) {
    clip_plane(poly, k, box.lo[k], +1.0);
    clip_plane(poly, k, box.hi[k], -1.0);
  }
  if (poly.n < 3) poly.n = 0;
  return poly;
}

}  // namespace magpie::emu
