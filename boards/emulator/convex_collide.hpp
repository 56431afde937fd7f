// Convex shapes of the robot and the world (capsules for arm links, oriented boxes for the
// hand, desk and obstacles, triangles of the true mesh) and their intersection test by GJK
// (libccd). No allocation: libccd's GJK works on the stack.
#pragma once
#include "algo/core/geometry.hpp"

namespace magpie::emu {

struct Capsule {
  Vec3 a, b;
  double radius;
};

struct OrientedBox {
  Pose3 pose = Pose3::Identity();  // box frame -> world; the box is [-half, half]
  Vec3 half = Vec3::Zero();
};

struct Triangle {
  Vec3 a, b, c;
};

bool intersects(const Capsule& c, const OrientedBox& b);
bool intersects(const Capsule& c, const Triangle& t);
bool intersects(const OrientedBox& a, const OrientedBox& b);
bool intersects(const OrientedBox& a, const Triangle& t);

}  // namespace magpie::emu
