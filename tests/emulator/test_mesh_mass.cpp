// Mass properties by the divergence theorem against closed-form boxes and a real scan.
#include <catch2/catch.hpp>

#include "algo/mesh/mass_properties.hpp"
#include "tests/emulator/mesh_test_shapes.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

TEST_CASE("mass properties of a box match the closed form", "[mesh]") {
  const double a = 0.06, b = 0.10, c = 0.15;
  const Eigen::Vector3f lo(0.3f, -0.2f, 0.7f);
  const mesh::Mesh box = test::box_mesh(lo, lo + Eigen::Vector3f(a, b, c));
  auto mp = mesh::mass_properties_from_density(box, 1000.0);
  REQUIRE(mp.ok());
  const double m = 1000.0 * a * b * c;
  CHECK(mp->volume == Approx(a * b * c).epsilon(1e-5));
  CHECK(mp->mass == Approx(m).epsilon(1e-5));
  CHECK(mp->com.x() == Approx(lo.x() + a / 2).epsilon(1e-5));
  CHECK(mp->com.y() == Approx(lo.y() + b / 2).epsilon(1e-5));
  CHECK(mp->com.z() == Approx(lo.z() + c / 2).epsilon(1e-5));
  CHECK(mp->inertia(0, 0) == Approx(m * (b * b + c * c) / 12).epsilon(1e-4));
  CHECK(mp->inertia(1, 1) == Approx(m * (a * a + c * c) / 12).epsilon(1e-4));
  CHECK(mp->inertia(2, 2) == Approx(m * (a * a + b * b) / 12).epsilon(1e-4));
  CHECK(std::abs(mp->inertia(0, 1)) < 1e-9);

  auto given = mesh::mass_properties_from_mass(box, 0.5);
  REQUIRE(given.ok());
  CHECK(given->mass == Approx(0.5));
  CHECK(given->inertia(2, 2) == Approx(0.5 * (a * a + b * b) / 12).epsilon(1e-4));
}

TEST_CASE("mass properties flip an inside-out mesh and reject an open one", "[mesh]") {
  mesh::Mesh box = test::box_mesh({0, 0, 0}, {0.1f, 0.1f, 0.1f});
  for (auto& f : box.faces) std::swap(f[1], f[2]);
  auto mp = mesh::mass_properties_from_density(box);
  REQUIRE(mp.ok());
  CHECK(mp->volume == Approx(1e-3).epsilon(1e-5));
  CHECK(mp->mass == Approx(0.6).epsilon(1e-5));  // default 600 kg/m^3

  mesh::Mesh sheet = test::box_mesh({0, 0, 0}, {0.1f, 0.1f, 0.0f});  // flat: no volume
  auto bad = mesh::mass_properties_from_density(sheet);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == Err::corrupt_data);
  CHECK(mesh::mass_properties_from_mass(box, -1).error().code == Err::bad_argument);
}

TEST_CASE("mass properties of the YCB cracker box scan are those of a 72x164x213 mm box", "[mesh][data]") {
  MAGPIE_REQUIRE_DATA("ycb/003_cracker_box/textured.obj");
  auto m = mesh::load_obj(test::data_path("ycb/003_cracker_box/textured.obj"));
  REQUIRE(m.ok());
  auto mp = mesh::mass_properties_from_mass(*m, 0.411);
  REQUIRE(mp.ok());
  const double box_volume = 0.072 * 0.164 * 0.213;
  CHECK(mp->volume > 0.85 * box_volume);
  CHECK(mp->volume < 1.05 * box_volume);
  const Eigen::Vector3f centre = mesh::bounds(*m).centre();
  CHECK((mp->com - centre.cast<double>()).norm() < 0.01);
  CHECK(mp->mass == Approx(0.411));
}
