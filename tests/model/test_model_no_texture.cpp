// Honest failure on an untextured object (issue 4 §8) where it stands in the firmware: on the
// emulator's textured desk. Every frame then has plenty of features (desk and room), so only
// what is left on the object after desk segmentation can tell; the textured box seen the same
// way must still be modelled.
#include <catch2/catch.hpp>

#include <cstring>
#include <opencv2/core.hpp>

#include "tools/bench/rendered_model.hpp"

using namespace magpie;

namespace {

rendered::RunResult run(const char* object, int views) {
  cv::setNumThreads(1);
  cv::setRNGSeed(1);
  auto scene = rendered::load_scene(object, 1);
  REQUIRE(scene.ok());
  rendered::RunSpec spec;
  spec.capture.views = views;
  return rendered::run_capture(**scene, spec);
}

}  // namespace

TEST_CASE("untextured box on the textured desk: no_texture with the points left on it", "[model][rendered]") {
  const rendered::RunResult r = run("builtin:plain", 24);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE_FALSE(r.status.ok());
  CHECK(r.status.code() == Err::no_texture);
  // The measured cause: points on the object against the points needed.
  CHECK(std::strstr(r.status.error().text, "model points on the object") != nullptr);
  CHECK(std::strstr(r.status.error().text, "need") != nullptr);
  CHECK(r.high_water_mib <= r.capacity_mib);
}

TEST_CASE("textured box on the same desk is modelled, not refused for texture", "[model][rendered]") {
  const rendered::RunResult r = run("builtin:box", 24);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE(r.status.ok());
  CHECK(r.summary.segment.kept >= 2000);
  CHECK(r.high_water_mib <= r.capacity_mib);
}
