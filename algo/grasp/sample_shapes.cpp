#include "algo/grasp/sample_shapes.hpp"

#include <cmath>

namespace magpie::grasp {
namespace {

struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed) : s(seed * 0x9e3779b97f4a7c15ull + 0x2545f4914f6cdd1dull) {}
  double uniform() {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  }
  double gauss() {
    const double u1 = std::max(uniform(), 1e-12), u2 = uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
};

void emit(std::vector<pc::OrientedPoint>& out, Rng& rng, const SampleParams& p, Vec3 x, Vec3 n) {
  x += p.noise * Vec3(rng.gauss(), rng.gauss(), rng.gauss());
  if (rng.uniform() < p.flipped) n = -n;
  pc::OrientedPoint o;
  o.x = float(x.x()), o.y = float(x.y()), o.z = float(x.z());
  o.nx = float(n.x()), o.ny = float(n.y()), o.nz = float(n.z());
  out.push_back(o);
}

// Random points on a triangle at the density of `spacing`.
void sample_triangle(std::vector<pc::OrientedPoint>& out, Rng& rng, const SampleParams& p, const Vec3& a,
                     const Vec3& b, const Vec3& c) {
  const Vec3 cr = (b - a).cross(c - a);
  const double area = 0.5 * cr.norm();
  if (area <= 0) return;
  const Vec3 n = cr.normalized();
  const double expect = area / (p.spacing * p.spacing);
  int k = static_cast<int>(expect);
  if (rng.uniform() < expect - k) ++k;
  for (int i = 0; i < k; ++i) {
    double r1 = rng.uniform(), r2 = rng.uniform();
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    emit(out, rng, p, a + r1 * (b - a) + r2 * (c - a), n);
  }
}

}  // namespace

std::vector<pc::OrientedPoint> sample_box(double sx, double sy, double sz, const SampleParams& p) {
  std::vector<pc::OrientedPoint> out;
  Rng rng(p.seed);
  const Vec3 lo = p.at - Vec3(sx / 2, sy / 2, 0);
  const double dims[3] = {sx, sy, sz};
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      if (axis == 2 && side == 0) continue;  // the underside stands on the desk
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      const double area = dims[a1] * dims[a2];
      const int k = static_cast<int>(area / (p.spacing * p.spacing));
      Vec3 n = Vec3::Zero();
      n[axis] = side ? 1 : -1;
      for (int i = 0; i < k; ++i) {
        Vec3 x = lo;
        x[axis] += side ? dims[axis] : 0;
        x[a1] += rng.uniform() * dims[a1];
        x[a2] += rng.uniform() * dims[a2];
        emit(out, rng, p, x, n);
      }
    }
  return out;
}

std::vector<pc::OrientedPoint> sample_cylinder(double r, double height, const SampleParams& p) {
  std::vector<pc::OrientedPoint> out;
  Rng rng(p.seed);
  const int side = static_cast<int>(2 * kPi * r * height / (p.spacing * p.spacing));
  for (int i = 0; i < side; ++i) {
    const double a = 2 * kPi * rng.uniform(), z = height * rng.uniform();
    const Vec3 n(std::cos(a), std::sin(a), 0);
    emit(out, rng, p, p.at + r * n + Vec3(0, 0, z), n);
  }
  const int top = static_cast<int>(kPi * r * r / (p.spacing * p.spacing));
  for (int i = 0; i < top; ++i) {
    const double a = 2 * kPi * rng.uniform(), rr = r * std::sqrt(rng.uniform());
    emit(out, rng, p, p.at + Vec3(rr * std::cos(a), rr * std::sin(a), height), Vec3::UnitZ());
  }
  return out;
}

std::vector<pc::OrientedPoint> sample_sphere(double r, const SampleParams& p) {
  std::vector<pc::OrientedPoint> out;
  Rng rng(p.seed);
  const int k = static_cast<int>(4 * kPi * r * r / (p.spacing * p.spacing));
  for (int i = 0; i < k; ++i) {
    const double z = 2 * rng.uniform() - 1, a = 2 * kPi * rng.uniform(), s = std::sqrt(1 - z * z);
    const Vec3 n(s * std::cos(a), s * std::sin(a), z);
    if (n.z() < -0.7) continue;  // the underside near the desk is unseen
    emit(out, rng, p, p.at + Vec3(0, 0, r) + r * n, n);
  }
  return out;
}

std::vector<pc::OrientedPoint> sample_mesh(const mesh::Mesh& m, const SampleParams& p) {
  std::vector<pc::OrientedPoint> out;
  if (m.vertices.empty()) return out;
  Rng rng(p.seed);
  Eigen::Vector3f lo = m.vertices[0], hi = m.vertices[0];
  for (const auto& v : m.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const Vec3 shift = p.at - Vec3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
  for (const auto& f : m.faces) {
    const Vec3 a = m.vertices[f[0]].cast<double>() + shift, b = m.vertices[f[1]].cast<double>() + shift,
               c = m.vertices[f[2]].cast<double>() + shift;
    const Vec3 cr = (b - a).cross(c - a);
    if (cr.norm() <= 0) continue;
    const double low = std::min({a.z(), b.z(), c.z()}) - p.at.z();
    if (cr.normalized().z() < -0.7 && low < 0.005) continue;
    sample_triangle(out, rng, p, a, b, c);
  }
  return out;
}

}  // namespace magpie::grasp
