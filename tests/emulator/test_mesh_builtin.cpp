// Built-in objects: closed, outward, graspable, textured with many trackable corners.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mass_properties.hpp"

using namespace magpie;

namespace {

int corner_count(const img::Image8& tex) {
  cv::Mat rgb(tex.height, tex.width, CV_8UC3, const_cast<std::uint8_t*>(tex.pixels.data()));
  cv::Mat gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, 5000, 0.01, 5);
  return static_cast<int>(corners.size());
}

}  // namespace

TEST_CASE("built-in objects are closed, outward-wound and fit the 85 mm gripper", "[mesh][builtin]") {
  for (auto name : mesh::builtin_names()) {
    INFO(name);
    auto m = mesh::make_builtin(name, 3);
    REQUIRE(m.ok());
    REQUIRE(mesh::validate(*m).ok());
    auto mp = mesh::mass_properties_from_density(*m);
    REQUIRE(mp.ok());
    const Eigen::Vector3f size = mesh::bounds(*m).size();
    // Positive volume close to the bounding volume's share for the shape (box 1, cylinder pi/4).
    const double fill = mp->volume / (size.x() * size.y() * size.z());
    CHECK(fill > 0.5);
    CHECK(fill < 1.0001);
    CHECK(mesh::bounds(*m).lo.z() == Approx(0).margin(1e-6));
    CHECK(std::min(size.x(), size.y()) < 0.085f);
    CHECK(m->textured() == (name != "plain"));
  }
  auto box = mesh::make_builtin("box");
  CHECK(mesh::bounds(*box).size().isApprox(Eigen::Vector3f(0.06f, 0.10f, 0.15f)));
  auto can = mesh::make_builtin("can");
  CHECK(mesh::bounds(*can).size().z() == Approx(0.10f));
  CHECK(mesh::bounds(*can).size().x() == Approx(0.066f).margin(1e-4));
  auto bottle = mesh::make_builtin("bottle");
  CHECK(mesh::bounds(*bottle).size().z() == Approx(0.19f));
  CHECK(mesh::make_builtin("teapot").error().code == Err::not_found);
}

TEST_CASE("built-in textures are deterministic, seed-dependent and rich in corners", "[mesh][builtin]") {
  auto a = mesh::make_builtin("can", 5), b = mesh::make_builtin("can", 5), c = mesh::make_builtin("can", 6);
  CHECK(a->texture.pixels == b->texture.pixels);
  CHECK(a->texture.pixels != c->texture.pixels);
  for (auto name : {"box", "can", "bottle"}) {
    INFO(name);
    auto m = mesh::make_builtin(name, 1);
    CHECK(corner_count(m->texture) > 1500);
  }
}
