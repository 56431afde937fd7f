// Vouched plain pixels on a curved surface (DenseParams::curve_vouched): a cylinder of radius
// 20 mm lying along x, seen by the close pair of the plane tests, corners 15 mm apart along it
// and 40 degrees apart round it (chords whose middles lie up to 1.2 mm inside the surface),
// textured with a blank square in the middle of every 2 cm cell (images with the emulator's
// noise, fixed seed). On the triangles' planes the vouched pixels lie on the chords (p90 1.25 mm
// off the cylinder, normals 9.9 degrees off); on the curved patches through the corners' normals
// they land near it (0.62 mm, the triangles left flat included) and take its normal (0.4).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"
#include "tests/model/dense_pair_scene.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

constexpr double kRadius = 0.02;
constexpr double kNoise = 1.4;

// The middle 12 mm of every 2 cm cell of (x, arc length) is blank.
bool in_blank_square(double u, double v) { return dense_scene::in_blank_square(u, v, 0.3); }

// The cylinder y^2 + z^2 = r^2 seen by camera c, textured by patchy(x, arc length); rays that
// miss it see a blank background (nothing there can match or vouch).
Frame render_cylinder(const BaCamera& c, cv::RNG& rng) {
  return dense_scene::render_view(
      c,
      [](const Vec3& o, const Vec3& d) {
        // |o + t d| in y, z = r: a t^2 + b t + cc = 0.
        const double a = d.y() * d.y() + d.z() * d.z(), b = 2 * (o.y() * d.y() + o.z() * d.z()),
                     cc = o.y() * o.y() + o.z() * o.z() - kRadius * kRadius;
        const double disc = b * b - 4 * a * cc;
        if (!(disc > 0 && a > 0)) return 128.0;
        const Vec3 p = o + ((-b - std::sqrt(disc)) / (2 * a)) * d;
        return dense_scene::patchy(p.x(), kRadius * std::atan2(p.z(), p.y()), 0.3);
      },
      kNoise, rng);
}

// Of the points in the blank squares (2 mm in from their edges: plain pixels, vouched or none).
struct CylinderErrors {
  long vouched = 0, curved = 0, plain_points = 0;
  double p90_mm = 0;       // their distance to the cylinder
  double normal_deg = 0;   // their median normal error against the cylinder's
};

CylinderErrors densify_cylinder(bool curve) {
  cv::RNG rng(17);
  DensePairInput in;
  dense_scene::set_plane_cameras(in);
  const Frame a = render_cylinder(in.ca, rng), b = render_cylinder(in.cb, rng);
  in.a = &a;
  in.b = &b;
  // The side the pair sees faces (0, -0.26, 0.15).
  const double facing = std::atan2(0.15, -0.26);
  for (int i = -3; i <= 3; ++i)
    for (int k = -2; k <= 2; ++k) {
      const double phi = facing + deg2rad(40.0 * k);
      dense_scene::add_corner(in, Vec3(0.015 * i, kRadius * std::cos(phi), kRadius * std::sin(phi)));
    }
  DenseParams p;
  p.vouch_share = 0.6;
  p.curve_vouched = curve;
  p.curve_normals = curve;
  const dense_scene::DenseRun r = dense_scene::run_dense_pair(in, p);
  CylinderErrors e;
  e.vouched = r.st.vouched;
  e.curved = r.st.vouched_curved;
  std::vector<double> d, ang;
  for (const auto& q : r.pts) {
    const Vec3 radial(0, q.y, q.z);
    const double arc = kRadius * std::atan2(q.z, q.y);
    bool inside = true;  // the 2 mm about the point blank too
    for (double du : {-0.002, 0.002})
      for (double dv : {-0.002, 0.002}) inside &= in_blank_square(q.x + du, arc + dv);
    if (!inside) continue;
    d.push_back(std::abs(radial.norm() - kRadius));
    ang.push_back(angle_between_deg(Vec3(q.nx, q.ny, q.nz), radial));
  }
  e.plain_points = static_cast<long>(d.size());
  REQUIRE(d.size() > 100);
  std::sort(d.begin(), d.end());
  std::sort(ang.begin(), ang.end());
  e.p90_mm = 1e3 * d[d.size() * 9 / 10];
  e.normal_deg = ang[ang.size() / 2];
  return e;
}

}  // namespace

TEST_CASE("dense: vouched plain pixels of a curved surface land on it and not on the chord", "[model]") {
  const CylinderErrors flat = densify_cylinder(false), curved = densify_cylinder(true);
  CAPTURE(flat.vouched, flat.plain_points, flat.p90_mm, flat.normal_deg, curved.vouched, curved.curved, curved.p90_mm,
          curved.normal_deg);
  REQUIRE(flat.vouched > 300);
  CHECK(flat.plain_points > flat.vouched / 2);
  CHECK(flat.curved == 0);
  CHECK(curved.vouched == flat.vouched);             // the same pixels vouched
  CHECK(curved.curved > 8 * curved.vouched / 10);    // nearly all on a curved patch
  CHECK(flat.p90_mm > 1.0);                          // the chords' middles lie inside
  CHECK(curved.p90_mm < 0.6 * flat.p90_mm);
  CHECK(curved.normal_deg < flat.normal_deg / 4);    // the cylinder's normal, not the chord's
}
