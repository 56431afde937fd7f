// Keyframes of the firmware's stream (ModelConfig::keyframes_only): only they get descriptors.
// By default they are the frames the frame store keeps for the dense stage; with
// ModelConfig::keyframe_every they are every k-th frame whatever the store keeps. Run on the
// emulator's rendered views of the built-in box, the store keeping every 3rd frame.
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "tools/bench/rendered_model.hpp"

using namespace magpie;

namespace {

// 24 views are 15 degrees apart: most tracks end within a frame, and only keyframes get new
// corners, so the features per frame are few; the test is about which frames are described.
void few_features(model::ModelConfig& c) { c.min_features = 1; }
void keyframes_every_2nd(model::ModelConfig& c) {
  few_features(c);
  c.keyframe_every = 2;
}

rendered::RunResult run(void (*tune)(model::ModelConfig&)) {
  cv::setNumThreads(1);
  cv::setRNGSeed(1);
  auto scene = rendered::load_scene("builtin:box", 1);
  REQUIRE(scene.ok());
  rendered::RunSpec spec;
  spec.capture.views = 24;
  spec.keep_frames = 8;  // every 3rd of 24
  spec.segment = false;  // the test is about the keyframes, not the object points 8 dense frames give
  spec.tune = tune;
  return rendered::run_capture(**scene, spec);
}

}  // namespace

TEST_CASE("modeling job: keyframes are the kept frames, or every keyframe_every-th frame when set", "[model][rendered]") {
  const rendered::RunResult kept = run(&few_features);
  const rendered::RunResult every2 = run(&keyframes_every_2nd);
  INFO((kept.status.ok() ? "" : kept.status.error().text));
  REQUIRE(kept.status.ok());
  REQUIRE(every2.status.ok());
  REQUIRE(kept.described.size() == 24);
  REQUIRE(every2.described.size() == 24);
  for (int f = 0; f < 24; ++f) {
    INFO("frame " << f);
    CHECK(kept.described[static_cast<std::size_t>(f)] == (f % 3 == 0 ? 1 : 0));
    CHECK(every2.described[static_cast<std::size_t>(f)] == (f % 2 == 0 ? 1 : 0));
  }
}
