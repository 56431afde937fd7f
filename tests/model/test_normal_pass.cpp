// The normal pass (model/normal_pass.hpp) on point clouds of known shape: a cylinder of radius
// 18 mm (the banana's) sampled with 0.3 mm of noise, its points carrying the normals of the
// chords a dense pair's triangles would give them (each 2 cm facet's normal, up to 34 degrees
// off at its ends), and a box's corner whose faces must keep their own normals.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory_resource>
#include <random>
#include <vector>

#include "algo/model/normal_pass.hpp"
#include "algo/model/triangulate.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

pc::OrientedPoint oriented(const Vec3& x, const Vec3& n) {
  pc::OrientedPoint q;
  q.x = static_cast<float>(x.x()), q.y = static_cast<float>(x.y()), q.z = static_cast<float>(x.z());
  q.nx = static_cast<float>(n.x()), q.ny = static_cast<float>(n.y()), q.nz = static_cast<float>(n.z());
  return q;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

TEST_CASE("normal pass: a cylinder's points get its normals instead of their facets'", "[model]") {
  constexpr double r = 0.018, facet = 2 * 0.6;  // facets of 0.6 rad: chords 2 cm long
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.0003);
  std::uniform_real_distribution<double> along(-0.04, 0.04), round(-1.8, 1.8);
  std::pmr::vector<pc::OrientedPoint> pts;
  std::vector<Vec3> truth;
  for (int i = 0; i < 8000; ++i) {
    const double a = round(rng), x = along(rng);
    const Vec3 radial(0, std::sin(a), std::cos(a));
    const double mid = (std::floor(a / facet) + 0.5) * facet;  // the facet's middle
    pts.push_back(oriented(Vec3(x, 0, 0) + (r + noise(rng)) * radial, Vec3(0, std::sin(mid), std::cos(mid))));
    truth.push_back(radial);
  }
  auto errors = [&] {
    std::vector<double> e;
    for (std::size_t i = 0; i < pts.size(); ++i) e.push_back(angle_between_deg(Vec3(pts[i].nx, pts[i].ny, pts[i].nz), truth[i]));
    return e;
  };
  const double before = median(errors());
  NormalPassParams p;
  p.enabled = true;
  p.chunk = 100;  // many units
  NormalPass pass(pts, p, std::pmr::get_default_resource());
  int steps = 0;
  const Budget one_unit{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
  while (pass.step(one_unit) == StepState::running) ++steps;
  const std::vector<double> after = errors();
  CAPTURE(before, median(after), pass.stats().cells, pass.stats().changed);
  CHECK(steps > 10);
  CHECK(before > 12);
  // What is left: the block is centred on the point's cell, not on the point (up to 2 mm along
  // the surface from it: 6 degrees of this curvature, 3 at the median).
  CHECK(median(after) < 5);
  CHECK(pass.stats().changed > 7600);
  for (double e : after) REQUIRE(e < 90);  // oriented as they were: out of the cylinder
}

TEST_CASE("normal pass: a box's faces keep their normals away from its edges", "[model]") {
  // Three faces of a 6 cm box meeting at the origin, 1.5 mm apart, their normals exact.
  std::pmr::vector<pc::OrientedPoint> pts;
  for (double u = 0.00075; u < 0.06; u += 0.0015)
    for (double v = 0.00075; v < 0.06; v += 0.0015) {
      pts.push_back(oriented(Vec3(u, v, 0), -Vec3::UnitZ()));
      pts.push_back(oriented(Vec3(u, 0, v), -Vec3::UnitY()));
      pts.push_back(oriented(Vec3(0, u, v), -Vec3::UnitX()));
    }
  const std::pmr::vector<pc::OrientedPoint> before = pts;
  NormalPassParams p;
  p.enabled = true;
  NormalPass pass(pts, p, std::pmr::get_default_resource());
  REQUIRE(pass.step(Budget::unlimited()) == StepState::done);
  std::vector<double> far_from_edges, all;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double e = angle_between_deg(Vec3(pts[i].nx, pts[i].ny, pts[i].nz), Vec3(before[i].nx, before[i].ny, before[i].nz));
    all.push_back(e);
    // On a face one coordinate is 0; its distance to the nearest edge is the smaller of the other two.
    const float c[3] = {pts[i].x, pts[i].y, pts[i].z};
    float lo = 1;
    for (float v : c)
      if (v > 0) lo = std::min(lo, v);
    if (lo > 0.008) far_from_edges.push_back(e);
  }
  CAPTURE(median(all), pass.stats().changed);
  REQUIRE(far_from_edges.size() > 3000);
  CHECK(*std::max_element(far_from_edges.begin(), far_from_edges.end()) < 0.5);
  CHECK(median(all) < 0.5);
}
