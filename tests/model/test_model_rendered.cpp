// Modeling a real YCB scan rendered by the emulator, judged from the TRUE mesh (issue 4): the
// firmware's streaming job is fed 60 views on three rings at 0.3 m with arm-like priors
// (2 mm / 0.3 deg per view) and the model must lie on the scan's surface, cover it and carry
// its normals. The bench's smaller capture (its 134-view run takes twice as long).
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "tests/support/test_data.hpp"
#include "tools/bench/rendered_model.hpp"

using namespace magpie;

TEST_CASE("rendered YCB cracker box: model on the true surface, covering it, with its normals", "[model][rendered]") {
  const std::string rel = "ycb/003_cracker_box";
  if (!test::data_exists(rel + "/textured.obj")) {
    WARN("SKIPPED: test data not found at " << test::data_path(rel));
    return;
  }
  cv::setNumThreads(1);
  cv::setRNGSeed(1);
  auto scene = rendered::load_scene(test::data_path(rel), 1);
  REQUIRE(scene.ok());
  rendered::RunSpec spec;
  spec.capture.views = 60;
  const rendered::RunResult r = rendered::run_capture(**scene, spec);
  INFO(r.status.error().text);
  REQUIRE(r.status.ok());
  CHECK(r.registered == spec.capture.views);
  CHECK(r.high_water_mib <= r.capacity_mib);
  // Corners tracked in the first view only, projected into the second, fill triangles too.
  CHECK(r.summary.dense.projected_accepted > 0);

  const rendered::SurfaceTruth truth((*scene)->meshes[0], (*scene)->object_pose);
  const rendered::Scores s = rendered::score(**scene, truth, r.model);
  WARN("cracker box, 60 views: " << s.points << " points, median " << s.median_mm << " mm, p90 " << s.p90_mm
                                 << " mm, coverage " << s.coverage_pct << " %, normal " << s.normal_median_deg << " deg");
  REQUIRE(s.points > 20000);
  // Targets median <= 1 mm, p90 <= 3 mm, normals <= 15 deg, with a margin (measured, as in
  // the bench: 0.35 / 0.85 mm, 5.9 deg; 40 views give 7.6 mm: rings 26 deg apart are too sparse).
  CHECK(s.median_mm < 0.7);
  CHECK(s.p90_mm < 2.0);
  CHECK(s.normal_median_deg < 10.0);
  // Coverage target is 80 %; measured 85.8 % with corners projected and every 3rd pixel filled
  // (73.6 % before, when the model filled the 200k-point capacity early): the floor keeps it.
  CHECK(s.coverage_pct > 80.0);
}

TEST_CASE("surface truth: distances and normals of points placed off a known box", "[model][rendered]") {
  // The judge itself: points at known offsets from the built-in box's faces.
  auto scene = rendered::load_scene("builtin:box", 3);
  REQUIRE(scene.ok());
  const emu::StudioScene& S = **scene;
  const rendered::SurfaceTruth truth(S.meshes[0], S.object_pose);
  const auto samples = mesh::sample_surface(S.meshes[0], 20000, 5, S.object_pose);
  std::vector<pc::OrientedPoint> off;
  for (const auto& q : samples) {
    pc::OrientedPoint p = q;
    const Vec3 n(q.nx, q.ny, q.nz);
    const Vec3 x = Vec3(q.x, q.y, q.z) + 0.002 * n;  // 2 mm out along the true normal
    p.x = static_cast<float>(x.x()), p.y = static_cast<float>(x.y()), p.z = static_cast<float>(x.z());
    off.push_back(p);
  }
  const rendered::Scores s = rendered::score(S, truth, off);
  CHECK(s.median_mm == Approx(2.0).margin(0.05));
  CHECK(s.normal_median_deg < 1.0);
  CHECK(s.coverage_pct > 95.0);
  // Flipped normals are errors of 180 degrees, not 0.
  for (auto& p : off) p.nx = -p.nx, p.ny = -p.ny, p.nz = -p.nz;
  CHECK(rendered::score(S, truth, off).normal_median_deg > 170.0);
}
