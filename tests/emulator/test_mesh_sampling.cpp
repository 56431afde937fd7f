// Area-weighted surface sampling: points on the surface, normals outward, deterministic.
#include <catch2/catch.hpp>

#include <cmath>

#include "algo/mesh/surface_sampling.hpp"
#include "tests/emulator/mesh_test_shapes.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

TEST_CASE("sample_surface puts points on the faces in proportion to area, normals outward", "[mesh]") {
  // 0.2 x 0.1 x 0.05 box: face areas 0.005 (z faces), 0.01 (y... ) per pair.
  const Eigen::Vector3f lo(-0.1f, -0.05f, 0.f), hi(0.1f, 0.05f, 0.05f);
  const mesh::Mesh box = test::box_mesh(lo, hi);
  const auto pts = mesh::sample_surface(box, 20000, 7);
  REQUIRE(pts.size() == 20000);
  int on_top = 0;
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  for (const auto& p : pts) {
    const Eigen::Vector3f x(p.x, p.y, p.z), n(p.nx, p.ny, p.nz);
    // On the surface: one coordinate on a face plane, the others within the box.
    const Eigen::Vector3f dlo = x - lo, dhi = hi - x;
    const float dist = std::min(dlo.minCoeff(), dhi.minCoeff());
    REQUIRE(std::abs(dist) < 1e-6f);
    REQUIRE(n.norm() == Approx(1).epsilon(1e-5));
    REQUIRE((x - c).dot(n) > 0);  // outward
    if (n.z() > 0.5f) ++on_top;
  }
  // Top area 0.02 of total 2*(0.02 + 0.01 + 0.005) = 0.07.
  CHECK(on_top / 20000.0 == Approx(0.02 / 0.07).margin(0.015));
}

TEST_CASE("sample_surface is the same for the same seed and differs for another", "[mesh]") {
  const mesh::Mesh box = test::box_mesh({0, 0, 0}, {1, 1, 1});
  const auto a = mesh::sample_surface(box, 100, 42), b = mesh::sample_surface(box, 100, 42),
             c = mesh::sample_surface(box, 100, 43);
  bool same = true, differ = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    same = same && a[i].x == b[i].x && a[i].y == b[i].y && a[i].z == b[i].z;
    differ = differ || a[i].x != c[i].x;
  }
  CHECK(same);
  CHECK(differ);
}

TEST_CASE("sample_surface applies the pose and colours points from the texture", "[mesh][data]") {
  MAGPIE_REQUIRE_DATA("ycb/005_tomato_soup_can/textured.obj");
  auto m = mesh::load_obj(test::data_path("ycb/005_tomato_soup_can/textured.obj"));
  REQUIRE(m.ok());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() << 1.0, 2.0, 0.75;
  const auto pts = mesh::sample_surface(*m, 5000, 1, pose);
  const auto b = mesh::bounds(*m, pose);
  const Eigen::Vector3f c = b.centre();
  int outward = 0, coloured = 0;
  for (const auto& p : pts) {
    const Eigen::Vector3f x(p.x, p.y, p.z);
    REQUIRE((x.array() >= b.lo.array() - 1e-5f).all());
    REQUIRE((x.array() <= b.hi.array() + 1e-5f).all());
    if ((x - c).dot(Eigen::Vector3f(p.nx, p.ny, p.nz)) > 0) ++outward;
    if (p.has_color && (p.r | p.g | p.b)) ++coloured;
  }
  // A can is convex apart from its rims and recessed lids (about 5% of the area here): the
  // rest of the normals point away from the centre.
  CHECK(outward > 0.9 * pts.size());
  CHECK(coloured > 0.95 * pts.size());
}
