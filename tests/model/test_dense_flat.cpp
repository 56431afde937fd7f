// Long dense triangles where the surface is flat (DenseParams::flat_edge_px): two cameras 0.3 m
// from a textured surface whose only corners lie on a 3 cm grid (50-60 px apart in the image,
// longer than max_edge_px). On a plane the long triangles are filled and their points lie
// on it; on a roof (two faces meeting at 40 degrees along a ridge) the triangles beside the ridge
// have a neighbour off their plane and stay empty, so no point is given a face's normal across it.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory_resource>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"
#include "tests/model/dense_pair_scene.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

const Intrinsics& kK = dense_scene::kSceneK;

// Surface z = h(x): a plane (slope 0) or a roof with its ridge along y at x = 0.
double height(double x, double slope) { return -slope * std::abs(x); }

double texture(double x, double y) {
  return 128 + 40 * std::sin(x * 900) * std::cos(y * 700) + 30 * std::sin((x + 2 * y) * 1300) +
         20 * std::cos((3 * x - y) * 2100);
}


// Ray cast onto the surface (a few fixed-point steps on z = h(x)).
Vec3 hit(const BaCamera& c, double u, double v, double slope) {
  const Vec3 o = camera_centre(c), d = c.R.transpose() * pixel_ray(kK, u, v);
  double s = -o.z() / d.z();
  for (int k = 0; k < 30; ++k) {
    const Vec3 p = o + s * d;
    s = (height(p.x(), slope) - o.z()) / d.z();
  }
  return o + s * d;
}

Frame render(const BaCamera& c, double slope) {
  Frame f;
  f.gray.create(480, 640, CV_8UC1);
  f.rgb.create(480, 640, CV_8UC3);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Vec3 p = hit(c, u, v, slope);
      const auto g = static_cast<std::uint8_t>(std::clamp(texture(p.x(), p.y()), 0.0, 255.0));
      f.gray.at<std::uint8_t>(v, u) = g;
      f.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
    }
  return f;
}

using Run = dense_scene::DenseRun;
using dense_scene::camera_at;

// Corner columns at x = x0 + 0.03 i (i = -2..2, those within +-0.06), rows 3 cm apart.
Run densify(double slope, double x0, const DenseParams& p) {
  DensePairInput in;
  in.ca = camera_at(Vec3(0, -0.26, 0.15));
  in.cb = camera_at(Vec3(0.06, -0.255, 0.15));
  const Frame a = render(in.ca, slope), b = render(in.cb, slope);
  in.a = &a;
  in.b = &b;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j) {
      const double x = x0 + 0.03 * i;
      if (std::abs(x) > 0.0601) continue;
      const Vec3 X(x, 0.03 * j, height(x, slope));
      dense_scene::add_corner(in, X);
    }
  return dense_scene::run_dense_pair(in, p);
}

}  // namespace

DenseParams flat_rule(double flat_edge_px) {
  DenseParams p;
  p.flat_edge_px = flat_edge_px;
  return p;
}

TEST_CASE("dense: long triangles are filled where the neighbourhood is flat, not across a ridge", "[model]") {
  SECTION("a plane: only the flat rule fills it, and its points lie on it") {
    const Run off = densify(0.0, 0.0, flat_rule(0));
    const Run on = densify(0.0, 0.0, flat_rule(100));
    CHECK(off.st.accepted == 0);  // every triangle is longer than max_edge_px
    REQUIRE(on.st.flat_used > 10);
    REQUIRE(on.st.accepted > 2000);
    int off_plane = 0;
    for (const auto& q : on.pts) off_plane += std::abs(q.z) > 0.001 || std::abs(q.nz) < 0.99;
    CHECK(off_plane < static_cast<int>(on.pts.size() / 100));
  }
  SECTION("a roof: the triangles spanning the ridge stay empty, the faces beside it are filled") {
    const double slope = std::tan(deg2rad(20));
    auto mid_air = [](const Run& r) {
      int n = 0;
      for (const auto& q : r.pts) n += std::abs(q.x) < 0.012;  // only a ridge-spanning triangle reaches there
      return n;
    };
    // Long triangles allowed everywhere (no flatness rule): the spanning ones are filled.
    DenseParams anywhere;
    anywhere.max_edge_px = 100;
    anywhere.max_edge_m = 0.065;
    CHECK(mid_air(densify(slope, 0.015, anywhere)) > 5);  // the plane test keeps a few near the corners
    const Run roof = densify(slope, 0.015, flat_rule(100));
    CHECK(mid_air(roof) == 0);
    REQUIRE(roof.st.accepted > 200);
    int wrong = 0;
    for (const auto& q : roof.pts) {
      const Vec3 face = Vec3(q.x < 0 ? -slope : slope, 0, 1).normalized();  // of z = -slope |x|
      wrong += std::abs(q.z - height(q.x, slope)) > 0.001 || Vec3(q.nx, q.ny, q.nz).dot(face) < std::cos(deg2rad(3));
    }
    CHECK(wrong < static_cast<int>(roof.pts.size() / 100));
  }
}
