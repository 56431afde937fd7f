// Corner births where the object is (TrackerParams::roi_quality): a dim, faintly textured disc
// on a bright, strongly textured background, as the shaded lower side of a round object sits on
// the lit desk. Without the region every birth goes to the background's stronger corners; with
// it the disc's corners are born first, and the background takes what is left.
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "algo/model/tracker.hpp"

using namespace magpie;

namespace {

constexpr int kW = 320, kH = 240;
const cv::Point2f kCentre(160, 120);
constexpr float kRadius = 60;

// 8x8 blocks of random grey: 30..230 outside the disc, 94..106 inside (a twentieth the contrast).
cv::Mat dim_disc_scene() {
  cv::Mat g(kH, kW, CV_8UC1);
  cv::RNG rng(7);
  for (int by = 0; by < kH; by += 8)
    for (int bx = 0; bx < kW; bx += 8) {
      const cv::Point2f c(static_cast<float>(bx + 4), static_cast<float>(by + 4));
      const cv::Point2f d = c - kCentre;
      const bool inside = d.dot(d) < kRadius * kRadius;
      const int v = inside ? rng.uniform(94, 107) : rng.uniform(30, 231);
      g(cv::Rect(bx, by, 8, 8)).setTo(v);
    }
  return g;
}

int inside_disc(const model::FrameFeatures& f, float margin) {
  int n = 0;
  for (const cv::Point2f& p : f.px) {
    const cv::Point2f d = p - kCentre;
    n += d.dot(d) < (kRadius - margin) * (kRadius - margin);
  }
  return n;
}

model::FrameFeatures births(const model::TrackerParams& p, cv::Vec3f roi) {
  model::Tracker t(p, model::Intrinsics{300, 300, kW / 2.0, kH / 2.0});
  const cv::Mat g = dim_disc_scene();
  model::FrameFeatures f;
  REQUIRE(t.begin_frame(g, f, true, roi));
  for (;;) {
    auto r = t.step_unit();
    REQUIRE(r);
    if (*r) break;
  }
  return f;
}

}  // namespace

TEST_CASE("tracker: births inside the object's region come first, at their own quality level", "[model][tracker]") {
  model::TrackerParams p;
  p.max_features = 150;
  p.quality = 0.01;
  const cv::Vec3f roi(kCentre.x, kCentre.y, kRadius);

  // Off (the default): the region is ignored, the frame's strongest corners win.
  const model::FrameFeatures off = births(p, roi);
  const model::FrameFeatures none = births(p, {});
  REQUIRE(off.size() == p.max_features);
  CHECK(off.px == none.px);
  const int off_inside = inside_disc(off, 4);

  p.roi_quality = 0.001;  // the disc's corners respond some 0.004 of the frame's best
  const model::FrameFeatures on = births(p, roi);
  REQUIRE(on.size() == p.max_features);  // the background fills what the disc cannot
  const int on_inside = inside_disc(on, 4);
  INFO("inside the disc: off " << off_inside << ", on " << on_inside);
  CHECK(off_inside <= 5);  // the disc's corners are far below the frame's quality level
  CHECK(on_inside >= 30);  // its block corners with contrast enough (46 here), all born before the background
  CHECK(on_inside < p.max_features);

  // Without a region given, roi_quality changes nothing.
  CHECK(births(p, {}).px == none.px);
}
