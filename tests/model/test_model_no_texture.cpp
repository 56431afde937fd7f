// Honest failure on an untextured object (issue 4 §8) where it stands in the firmware: on the
// emulator's textured desk. Every frame then has plenty of features (desk and room), so only
// what is left on the object after desk segmentation can tell: how much of its surface shows
// texture (model/object_texture.hpp). At 60 views the plain box left 2297 points after
// segmentation (a sheet of its blank face placed over its top) and was modelled. The textured
// box seen the same way must still be modelled.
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

TEST_CASE("untextured box on the textured desk, 24 views: no_texture with the texture measured on it", "[model][rendered]") {
  const rendered::RunResult r = run("builtin:plain", 24);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE_FALSE(r.status.ok());
  CHECK(r.status.code() == Err::no_texture);
  // The measured cause: the textured share of the object's surface against the share needed.
  CHECK(std::strstr(r.status.error().text, "textured (need") != nullptr);
  CHECK(std::strstr(r.status.error().text, "need") != nullptr);
  CHECK(r.high_water_mib <= r.capacity_mib);
}

TEST_CASE("untextured box on the textured desk, 60 views: no_texture although thousands of points stand there", "[model][rendered]") {
  const rendered::RunResult r = run("builtin:plain", 60);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE_FALSE(r.status.ok());
  CHECK(r.status.code() == Err::no_texture);
  CHECK(std::strstr(r.status.error().text, "textured (need") != nullptr);
  // Not for want of points: the object keeps more than the count the job asks for.
  CHECK(r.summary.segment.kept >= fw::streaming_model_config(fw::ModelingConfig{}).min_object_points);
  CHECK(r.summary.texture.samples > 0);
  CHECK(r.summary.texture.share() < fw::streaming_model_config(fw::ModelingConfig{}).min_texture_share);
  CHECK(r.high_water_mib <= r.capacity_mib);
}

TEST_CASE("textured box on the same desk is modelled, not refused for texture", "[model][rendered]") {
  for (int views : {24, 60}) {
    INFO(views << " views");
    const rendered::RunResult r = run("builtin:box", views);
    INFO((r.status ? "modelled" : r.status.error().text));
    REQUIRE(r.status.ok());
    CHECK(r.summary.segment.kept >= 2000);
    CHECK(r.summary.texture.share() >= fw::streaming_model_config(fw::ModelingConfig{}).min_texture_share);
    CHECK(r.high_water_mib <= r.capacity_mib);
  }
}
