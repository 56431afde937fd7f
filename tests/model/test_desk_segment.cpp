// Desk segmentation when the desk is barely reconstructed: the object's vertical sides then
// hold as many points in a thin horizontal band as the desk does, and that band must not be
// taken for the desk (it cut away the lower fifth of cans and boxes).
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <cmath>
#include <cstring>
#include <random>

#include "algo/model/desk_segment.hpp"
#include "tools/bench/rendered_model.hpp"

using namespace magpie;
using namespace magpie::model;

TEST_CASE("desk segmentation: a sparse desk under a tall can is found below the can, not through it", "[model]") {
  // A can of radius 3.5 cm and height 6 cm on a desk at z = 0.7 with 1 mm noise: 6000 points
  // on its wall, 300 on its top, and only 80 on the desk around it (fewer than any 4 mm band of
  // the wall holds).
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.001);
  std::uniform_real_distribution<double> ang(0, 2 * M_PI), h(0, 0.06), rr(0.05, 0.25), unit(0, 1);
  const double desk_z = 0.7, r = 0.035;
  const Vec3 object(0.4, 0.1, desk_z + 0.03);
  std::pmr::vector<pc::OrientedPoint> pts;
  auto add = [&](const Vec3& x, bool on_object) {
    pc::OrientedPoint q{};
    q.x = static_cast<float>(x.x() + noise(rng));
    q.y = static_cast<float>(x.y() + noise(rng));
    q.z = static_cast<float>(x.z() + noise(rng));
    q.r = on_object ? 255 : 0;
    pts.push_back(q);
  };
  int on = 0;
  for (int i = 0; i < 6000; ++i, ++on) {
    const double a = ang(rng);
    add(Vec3(object.x() + r * std::cos(a), object.y() + r * std::sin(a), desk_z + h(rng)), true);
  }
  for (int i = 0; i < 300; ++i, ++on) {
    const double a = ang(rng), s = r * std::sqrt(unit(rng));
    add(Vec3(object.x() + s * std::cos(a), object.y() + s * std::sin(a), desk_z + 0.06), true);
  }
  for (int i = 0; i < 80; ++i) {
    const double a = ang(rng), s = rr(rng);
    add(Vec3(object.x() + s * std::cos(a), object.y() + s * std::sin(a), desk_z), false);
  }
  std::pmr::vector<pc::OrientedPoint> all = pts;
  auto on_object = [](const std::pmr::vector<pc::OrientedPoint>& v) {
    long n = 0;
    for (const auto& q : v) n += q.r == 255;
    return n;
  };
  DeskSegmentParams p;
  p.up = Vec3::UnitZ();
  const DeskSegmentStats st = segment_on_desk(pts, object, p);
  const double plane_z = st.plane_found ? -st.offset / st.normal.z() : 0;
  INFO("plane " << st.plane_found << " at z " << plane_z << ", inliers " << st.plane_inliers);
  // Either the desk itself or no plane (then the radius crop keeps the desk's few points too).
  if (st.plane_found) CHECK(std::abs(plane_z - desk_z) < 0.002);
  const long kept_on = on_object(pts);
  INFO("kept " << st.kept << ", on the object " << kept_on << " of " << on);
  CHECK(kept_on >= 0.95 * on);  // at most the wall's lowest 4 mm goes with the desk
  // The same cloud without the rule: a slice through the wall is taken for the desk.
  p.max_below = 1e9;
  const DeskSegmentStats cut = segment_on_desk(all, object, p);
  INFO("without the rule: plane " << cut.plane_found << " at z " << -cut.offset / cut.normal.z() << ", kept on the object "
                                   << on_object(all));
  CHECK(on_object(all) < 0.8 * on);  // (the premise of this test)
}

TEST_CASE("desk segmentation in bounded chunks: the one-shot call's plane and points, on a rendered model", "[model][rendered]") {
  // The firmware's dense points of the built-in box (24 views; segmentation off in the job),
  // segmented once in one call and once a unit per slice. Its dense pairs see next to nothing
  // of the desk, so with the firmware's parameters no plane is found (the radius crop); with
  // world up unknown, a face of the box is taken for the plane. Both must come out the same.
  cv::setNumThreads(1);
  cv::setRNGSeed(1);
  auto scene = rendered::load_scene("builtin:box", 1);
  REQUIRE(scene.ok());
  rendered::RunSpec spec;
  spec.capture.views = 24;
  spec.segment = false;
  const rendered::RunResult r = rendered::run_capture(**scene, spec);
  INFO((r.status ? "modelled" : r.status.error().text));
  REQUIRE(r.status.ok());
  fw::ModelingConfig fc;
  fc.segment = true;
  const model::ModelConfig mc = fw::streaming_model_config(fc);
  const Vec3 object = (*scene)->object_centre();
  for (const bool up_known : {true, false}) {
    DeskSegmentParams p = mc.segment;
    p.radius = mc.crop_radius;
    if (!up_known) p.up = Vec3::Zero();
    std::pmr::vector<pc::OrientedPoint> once(r.model.begin(), r.model.end()), chunked = once;
    const DeskSegmentStats a = segment_on_desk(once, object, p);
    DeskSegmenter seg(chunked, object, p);
    const Budget expired{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};  // one unit per step
    int steps = 1;
    while (seg.step(expired) == StepState::running) ++steps;
    const DeskSegmentStats& b = seg.stats();
    INFO("up known " << up_known << ": " << r.model.size() << " points, plane " << a.plane_found << " normal z "
                     << a.normal.z() << ", inliers " << a.plane_inliers << ", kept " << a.kept << ", " << steps << " units");
    CHECK(a.plane_found == !up_known);  // the premises above
    CHECK(b.plane_found == a.plane_found);
    CHECK(b.normal == a.normal);
    CHECK(b.offset == a.offset);
    CHECK(b.plane_inliers == a.plane_inliers);
    CHECK(b.kept == a.kept);
    CHECK(b.removed == a.removed);
    if (!up_known) CHECK(a.removed > 0);  // the face's plane cuts the box
    REQUIRE(chunked.size() == once.size());
    CHECK(std::memcmp(chunked.data(), once.data(), once.size() * sizeof(pc::OrientedPoint)) == 0);
    // Bounded units: three passes over the points in chunks (and the hypotheses a few at a time).
    CHECK(steps > 3 * static_cast<int>(r.model.size() / static_cast<std::size_t>(p.chunk_points)));
  }
}
