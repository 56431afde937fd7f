// The layer check on points sampled from the built-in box's true mesh (as the emulator renders
// it, 0.5 mm noise), with a wrong dense triangle's sheet floating off one face as the mission's
// box model had it (5 mm off the -y face, its normal tilted 8 degrees), and on the true surfaces
// it must keep: the whole box, and two opposite-facing sheets 5 mm apart (a thin wall).
// Densities as in the mission's merged model: its faces hold 1-3 points a mm^2 from several
// overlapping pairs (150k samples over the box: 2.6), a wrong triangle one pair's fill (1).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/surface_sampling.hpp"
#include "algo/model/layer_check.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

std::vector<pc::OrientedPoint> noisy_box(std::size_t count, std::uint64_t seed) {
  auto m = mesh::make_builtin("box", 1);
  REQUIRE(m.ok());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.0005);
  std::vector<pc::OrientedPoint> out = mesh::sample_surface(*m, count, seed);
  for (auto& p : out) {
    p.x += static_cast<float>(noise(rng)), p.y += static_cast<float>(noise(rng)), p.z += static_cast<float>(noise(rng));
  }
  return out;
}

// A flat patch of points on the plane through `o` with normal `n`, spanning `half` either way
// along the two in-plane axes, at `pitch`.
void add_sheet(std::vector<pc::OrientedPoint>& pts, const Vec3& o, const Vec3& n, double half, double pitch) {
  const Vec3 a = n.unitOrthogonal(), b = n.cross(a);
  for (double s = -half; s <= half; s += pitch)
    for (double t = -half; t <= half; t += pitch) {
      const Vec3 x = o + s * a + t * b;
      pc::OrientedPoint p;
      p.x = static_cast<float>(x.x()), p.y = static_cast<float>(x.y()), p.z = static_cast<float>(x.z());
      p.nx = static_cast<float>(n.x()), p.ny = static_cast<float>(n.y()), p.nz = static_cast<float>(n.z());
      pts.push_back(p);
    }
}

struct Bounds {
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
};
Bounds bounds_of(const std::vector<pc::OrientedPoint>& pts) {
  Bounds b;
  for (const auto& p : pts) {
    const Vec3 x(p.x, p.y, p.z);
    b.lo = b.lo.cwiseMin(x), b.hi = b.hi.cwiseMax(x);
  }
  return b;
}

std::vector<bool> run(const std::vector<pc::OrientedPoint>& pts, const Budget& budget, int* steps = nullptr,
                      LayerCheckStats* stats = nullptr, const LayerCheckParams& params = {}) {
  LayerCheck check(pts, params, std::pmr::get_default_resource());
  int n = 1;
  while (check.step(budget) == StepState::running) ++n;
  if (steps) *steps = n;
  if (stats) *stats = check.stats();
  std::vector<bool> drops(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) drops[i] = check.drops(i);
  return drops;
}

}  // namespace

TEST_CASE("layer check: a wrong triangle's sheet 5 mm off the box face goes, the box stays", "[model]") {
  std::vector<pc::OrientedPoint> pts = noisy_box(150000, 3);
  const Bounds b = bounds_of(pts);
  const std::size_t true_points = pts.size();
  // The sheet off the -y face, at the box's mid height, 16 mm across at 1 mm pitch, its normal
  // tilted like the mission's.
  const Vec3 tilted = Vec3(-0.13, -0.99, 0.11).normalized();
  const Vec3 centre(0.5 * (b.lo.x() + b.hi.x()), b.lo.y() - 0.005, 0.5 * (b.lo.z() + b.hi.z()));
  add_sheet(pts, centre, tilted, 0.008, 0.001);
  const std::size_t sheet_points = pts.size() - true_points;
  REQUIRE(sheet_points > 100);

  // By default the sheet's judged cells go; with `rim` also its thinly filled edge cells.
  for (const bool rim : {false, true}) {
    LayerCheckParams params;
    params.rim = rim;
    LayerCheckStats st;
    const std::vector<bool> drops = run(pts, Budget::unlimited(), nullptr, &st, params);
    std::size_t sheet_dropped = 0, true_dropped = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) (i < true_points ? true_dropped : sheet_dropped) += drops[i];
    INFO("rim " << rim << ": " << sheet_dropped << " of " << sheet_points << " sheet points and " << true_dropped << " of "
                << true_points << " box points dropped; " << st.pairs << " layer pairs, " << st.cells_marked << " of "
                << st.cells << " cells marked");
    CHECK_FALSE(st.skipped);
    CHECK(sheet_dropped >= sheet_points * (rim ? 9 : 3) / (rim ? 10 : 4));
    CHECK(true_dropped <= true_points / 200);
  }
}

TEST_CASE("layer check: the clean box and a thin wall lose nothing", "[model]") {
  std::vector<pc::OrientedPoint> pts = noisy_box(150000, 8);
  const std::size_t box_points = pts.size();
  // A wall 5 mm thick beside the box: its two faces face away from each other.
  add_sheet(pts, Vec3(0.3, 0.3, 0.1), Vec3::UnitX(), 0.02, 0.001);
  add_sheet(pts, Vec3(0.305, 0.3, 0.1), -Vec3::UnitX(), 0.02, 0.001);
  const std::vector<bool> drops = run(pts, Budget::unlimited());
  std::size_t box_dropped = 0, wall_dropped = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) (i < box_points ? box_dropped : wall_dropped) += drops[i];
  INFO(box_dropped << " box and " << wall_dropped << " wall points dropped");
  CHECK(box_dropped <= box_points / 200);
  CHECK(wall_dropped == 0);
}

TEST_CASE("layer check: in slices it marks exactly what one call marks, and bad parameters disable it", "[model]") {
  std::vector<pc::OrientedPoint> pts = noisy_box(150000, 5);
  const Bounds b = bounds_of(pts);
  add_sheet(pts, Vec3(b.lo.x() - 0.005, 0.5 * (b.lo.y() + b.hi.y()), 0.5 * (b.lo.z() + b.hi.z())), -Vec3::UnitX(), 0.008,
            0.001);
  const std::vector<bool> whole = run(pts, Budget::unlimited());
  // A budget that is always expired: one chunk per call, as the firmware's slices run it.
  const Budget expired{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
  int steps = 0;
  const std::vector<bool> sliced = run(pts, expired, &steps);
  CHECK(steps > 10);
  CHECK(sliced == whole);
  CHECK(std::count(whole.begin(), whole.end(), true) > 100);

  LayerCheckParams bad;
  bad.max_gap = bad.min_gap;  // an empty probe range
  LayerCheck off(pts, bad, std::pmr::get_default_resource());
  CHECK(off.step(Budget::unlimited()) == StepState::done);
  CHECK_FALSE(off.drops(0));
  CHECK(off.stats().cells == 0);
}
