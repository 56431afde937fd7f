// Patch expansion (algo/model/expand.hpp) on a rendered plane seen by four cameras of a ring:
// from a small patch of model points it grows over a textured plane and stays on it, inside the
// crop; over a blank plane it goes only its plain steps beyond the patch; a patch 5 mm off the
// textured plane finds nothing its views agree on; judged about each window's shading plane, a
// patch 5 mm off a smoothly shaded plane grows no sheet there; with seed verification, a clump
// of model points 5 mm off the textured plane seeds nothing and leaves the model.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory_resource>
#include <vector>

#include "algo/model/expand.hpp"
#include "tests/model/dense_pair_scene.hpp"

using namespace magpie;
using namespace magpie::model;
using namespace magpie::model::dense_scene;

namespace {

double wood(double x, double y) {
  return 128 + 35 * std::sin(x * 900 + 2 * std::sin(y * 400)) + 25 * std::cos(y * 1300 + x * 300);
}
double blank(double, double) { return 120; }
// Smooth shading: a ramp of about 10^4 grey levels per metre (8 levels over a 7-pixel window at
// 0.26 m), bending by about a level over a window.
double ramp(double x, double y) { return 128 + 100 * std::sin(x * 100 + y * 30); }

struct Run {
  ExpandStats st;
  std::vector<pc::OrientedPoint> added;
  std::vector<pc::OrientedPoint> kept;  // the original points left
  std::size_t original = 0;
};

template <class Texture>
Run expand_on_plane(Texture tex, double patch_z, const ExpandParams& p, const std::vector<Vec3>& extra = {}) {
  cv::RNG rng(7);
  std::vector<ExpandView> views;
  for (double az : {-0.25, -0.08, 0.08, 0.25}) {
    const Vec3 eye(0.26 * std::sin(az), -0.26 * std::cos(az), 0.15);
    ExpandView v;
    v.cam = camera_at(eye);
    v.frame = render_plane(v.cam, tex, 1.0, rng);
    views.push_back(std::move(v));
  }
  std::pmr::vector<pc::OrientedPoint> pts;
  pts.reserve(20000);
  for (int i = -6; i <= 6; ++i)
    for (int j = -6; j <= 6; ++j) {
      if (i * i + j * j > 36) continue;
      pc::OrientedPoint q;
      q.x = static_cast<float>(0.0015 * i), q.y = static_cast<float>(0.0015 * j), q.z = static_cast<float>(patch_z);
      q.nz = 1;
      pts.push_back(q);
    }
  for (const Vec3& x : extra) {
    pc::OrientedPoint q;
    q.x = static_cast<float>(x.x()), q.y = static_cast<float>(x.y()), q.z = static_cast<float>(x.z());
    q.nz = 1;
    pts.push_back(q);
  }
  ExpandFloor fl;
  fl.plane = true;
  fl.offset = 0.05;  // a floor 5 cm below the plane
  fl.radius = 0.03;  // the crop
  Run r;
  r.original = pts.size();
  PatchExpander e(pts, views, kSceneK, p, fl, {}, std::pmr::get_default_resource());
  REQUIRE(e.step(Budget::unlimited()) == StepState::done);
  r.st = e.stats();
  r.original -= static_cast<std::size_t>(r.st.dropped);  // dropped original points leave the front
  r.added.assign(pts.begin() + static_cast<std::ptrdiff_t>(r.original), pts.end());
  r.kept.assign(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(r.original));
  return r;
}

ExpandParams params() {
  ExpandParams p;
  p.enabled = true;
  p.max_reach = 0;  // the crop bounds the growth
  return p;
}

}  // namespace

TEST_CASE("patch expansion grows over a textured plane and stays on it", "[model][expand]") {
  const Run r = expand_on_plane(wood, 0.0, params());
  INFO("added textured " << r.st.textured << " plain " << r.st.plain << ", rejected ncc " << r.st.rej_ncc << " edge "
                         << r.st.rej_edge << " floor " << r.st.rej_floor);
  // The crop's disc of 3 cm holds about 280 cells of 3 mm beyond the 0.9 cm patch.
  CHECK(r.st.textured > 150);
  double worst = 0, farthest = 0;
  for (const auto& q : r.added) {
    worst = std::max(worst, std::abs(static_cast<double>(q.z)));
    farthest = std::max(farthest, std::hypot(static_cast<double>(q.x), static_cast<double>(q.y)));
    CHECK(q.nz == Approx(1.0f));
  }
  CHECK(worst < 0.0006);
  CHECK(farthest <= 0.03);
  CHECK(farthest > 0.02);
}

TEST_CASE("patch expansion over a blank plane goes only its plain steps", "[model][expand]") {
  ExpandParams p = params();
  const Run r = expand_on_plane(blank, 0.0, p);
  CHECK(r.st.textured == 0);
  CHECK(r.st.plain > 0);
  double farthest = 0;
  for (const auto& q : r.added) farthest = std::max(farthest, std::hypot(static_cast<double>(q.x), static_cast<double>(q.y)));
  // The patch reaches 9 mm; plain_generations steps of step_m beyond it at most.
  CHECK(farthest <= 0.009 + p.plain_generations * p.step_m + 1e-4);
}

TEST_CASE("patch expansion finds nothing from a patch 5 mm off a textured plane", "[model][expand]") {
  const Run r = expand_on_plane(wood, 0.005, params());
  INFO("candidates " << r.st.candidates << ", added textured " << r.st.textured << " plain " << r.st.plain);
  CHECK(r.st.candidates > 20);
  CHECK(r.st.textured + r.st.plain <= r.st.candidates / 20);
}

TEST_CASE("patch expansion about the shading plane grows no sheet 5 mm off a smoothly shaded plane", "[model][expand]") {
  ExpandParams p = params();
  p.detrend = true;
  const Run off = expand_on_plane(ramp, 0.005, p);
  INFO("off: candidates " << off.st.candidates << ", added textured " << off.st.textured << " plain " << off.st.plain);
  CHECK(off.st.candidates > 20);
  CHECK(off.st.textured + off.st.plain <= off.st.candidates / 20);
  // On the plane the ramp is the same from every side: it grows its plain steps there.
  const Run on = expand_on_plane(ramp, 0.0, p);
  INFO("on: added textured " << on.st.textured << " plain " << on.st.plain << ", rejected plain " << on.st.rej_plain);
  CHECK(on.st.plain > 20);
  for (const auto& q : on.added) CHECK(std::abs(q.z) < 0.0006);
  // Without the shading plane, the ramp passes NCC at the wrong depth and the sheet grows.
  p.detrend = false;
  const Run raw = expand_on_plane(ramp, 0.005, p);
  INFO("raw: added textured " << raw.st.textured << " plain " << raw.st.plain);
  CHECK(raw.st.textured + raw.st.plain > off.st.textured + off.st.plain + 20);
}

TEST_CASE("patch expansion with seed verification drops a clump 5 mm off the textured plane", "[model][expand]") {
  // A clump of 25 points 1.5 mm apart, 5 mm above the plane, beside the patch on it.
  std::vector<Vec3> clump;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) clump.emplace_back(0.014 + 0.0015 * i, -0.003 + 0.0015 * j, 0.005);
  ExpandParams p = params();
  p.verify_seeds = true;
  p.drop_unverified = true;
  const Run r = expand_on_plane(wood, 0.0, p, clump);
  INFO("dropped " << r.st.dropped << ", unverified " << r.st.unverified_seeds << ", added textured " << r.st.textured);
  CHECK(r.st.dropped > 0);
  int off = 0;
  for (const auto& q : r.kept) off += std::abs(q.z) > 0.003;
  for (const auto& q : r.added) off += std::abs(q.z) > 0.003;
  // The clump's outer points, the ones with room to grow, are judged and go; none grow.
  CHECK(off <= 25 - r.st.dropped);
  CHECK(r.st.dropped >= 12);
  CHECK(r.st.textured > 150);  // the patch on the plane still grows
  // Without verification the clump stays and its points seed like the others.
  p.verify_seeds = false;
  p.drop_unverified = false;
  const Run raw = expand_on_plane(wood, 0.0, p, clump);
  int raw_off = 0;
  for (const auto& q : raw.kept) raw_off += std::abs(q.z) > 0.003;
  CHECK(raw_off == 25);
}
