#include "boards/emulator/convex_collide.hpp"

#include <ccd/ccd.h>

namespace magpie::emu {
namespace {

Vec3 dir_of(const ccd_vec3_t* d) { return Vec3(d->v[0], d->v[1], d->v[2]); }
void put(const Vec3& p, ccd_vec3_t* out) {
  out->v[0] = p.x();
  out->v[1] = p.y();
  out->v[2] = p.z();
}

void support_capsule(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto& c = *static_cast<const Capsule*>(obj);
  const Vec3 d = dir_of(dir);
  const Vec3 end = d.dot(c.b - c.a) > 0 ? c.b : c.a;
  const double n = d.norm();
  put(n > 0 ? Vec3(end + c.radius * d / n) : end, out);
}

void support_box(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto& b = *static_cast<const OrientedBox*>(obj);
  const Vec3 local = b.pose.linear().transpose() * dir_of(dir);
  const Vec3 corner(local.x() >= 0 ? b.half.x() : -b.half.x(), local.y() >= 0 ? b.half.y() : -b.half.y(),
                    local.z() >= 0 ? b.half.z() : -b.half.z());
  put(b.pose * corner, out);
}

void support_triangle(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const auto& t = *static_cast<const Triangle*>(obj);
  const Vec3 d = dir_of(dir);
  const double da = d.dot(t.a), db = d.dot(t.b), dc = d.dot(t.c);
  put(da >= db && da >= dc ? t.a : (db >= dc ? t.b : t.c), out);
}

bool gjk(const void* a, ccd_support_fn sa, const void* b, ccd_support_fn sb) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = sa;
  ccd.support2 = sb;
  ccd.max_iterations = 100;
  return ccdGJKIntersect(a, b, &ccd) != 0;
}

}  // namespace

bool intersects(const Capsule& c, const OrientedBox& b) { return gjk(&c, support_capsule, &b, support_box); }
bool intersects(const Capsule& c, const Triangle& t) { return gjk(&c, support_capsule, &t, support_triangle); }
bool intersects(const OrientedBox& a, const OrientedBox& b) { return gjk(&a, support_box, &b, support_box); }
bool intersects(const OrientedBox& a, const Triangle& t) { return gjk(&a, support_box, &t, support_triangle); }

}  // namespace magpie::emu
