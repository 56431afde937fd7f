// The planner's two shortcuts, checked on the YCB models. The F3 bound table
// (algo/grasp/manip_bound) must never be below the manipulability the arm really has at a
// flange pose, checked at joint configurations the table's grid never sampled, and never above
// the F3 of any candidate that went through IK. The palm certificate (an approach whose every
// candidate has a voxel inside its palm is not built) must hold for every candidate it skips.
// The hierarchical search using both must still find the exhaustive optimum. The seed and cell
// bounds on F2 (F1, F3 >= 0) must be below every candidate the seed or cell can produce,
// including the seat's turn of the closing axis: exhaustive search with check_bounds compares
// every candidate it builds with the bounds of its seed, its B cell and its C cell.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/kinematics/forward.hpp"
#include "algo/mesh/mesh.hpp"
#include "boards/emulator/board_desc.hpp"
#include "tests/grasp/ycb_objects.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

const auto& kBoard = emu::kEmulatorBoard;

struct Table {
  double manip_ref = grasp::reference_manipulability(kBoard.arm);
  grasp::ManipBoundParams params;
  std::vector<std::uint8_t> mem = std::vector<std::uint8_t>(grasp::ManipBound::bytes(params));
  grasp::ManipBound bound;
  Table() { REQUIRE(bound.build(kBoard.arm, params, manip_ref, mem).ok()); }
};

const Table& table() {
  static const Table t;
  return t;
}

struct Planned {
  std::vector<unsigned char> mem = std::vector<unsigned char>(16u << 20);
  Arena arena{"planning", mem.data(), mem.size()};
  grasp::PlanJob job;
};

std::unique_ptr<Planned> plan(const std::vector<pc::OrientedPoint>& pts, double mass, bool exhaustive,
                              const grasp::ManipBound* bound, bool check_certificates = false,
                              bool check_bounds = false, double area_band = grasp::PlannerParams{}.area_band) {
  auto p = std::make_unique<Planned>();
  grasp::PlanRequest req;
  req.voxel.voxel = kBoard.voxel_size;
  req.voxel.table_z = 0.4;
  req.voxel.mass = mass;
  req.planner.exhaustive = exhaustive;
  req.planner.manip_ref = table().manip_ref;
  req.planner.manip_bound = bound;
  req.planner.check_certificates = check_certificates;
  req.planner.check_bounds = check_bounds;
  req.planner.area_band = area_band;
  req.planner.approach_margin = kBoard.approach_margin;  // as the firmware plans
  REQUIRE(p->job.start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena).ok());
  REQUIRE(p->job.step(Budget::unlimited()) == StepState::done);
  return p;
}

// Oriented points from the object's true mesh, standing on the desk at z 0.4; none (and a
// warning) when the shared data lacks it.
std::vector<pc::OrientedPoint> ycb_points(const test::YcbObject& o) {
  const auto m = test::load_ycb(o);
  if (!m) return {};
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.0, 0.4);
  sp.seed = 11;
  return grasp::sample_mesh(*m, sp);
}

}  // namespace

TEST_CASE("the manipulability bound is above w at joint configurations off its grid", "[grasp][bound]") {
  const Table& t = table();
  const ArmModel& arm = kBoard.arm;
  std::uint64_t s = 0x2545f4914f6cdd1dull;  // fixed: deterministic samples
  auto uniform = [&s]() {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  };
  int inside = 0, below_half = 0, broken = 0;
  double worst = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    JointVector q;
    for (int i = 0; i < kArmJoints; ++i) {
      const double lo = std::max(arm.joints[i].lo, -kPi), hi = std::min(arm.joints[i].hi, kPi);
      q[i] = lo + (hi - lo) * uniform();
    }
    const Pose3 f = kin::flange_pose(arm, q);
    const double w = kin::manipulability(arm, q);
    // The IK stops within 1 mm and 0.01 rad of its target: the bound is asked at the target.
    const Vec3 p = f.translation() + 0.001 * Vec3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1) / std::sqrt(3.0);
    const Vec3 a = (f.linear().col(2) + 0.01 * Vec3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1) / std::sqrt(3.0))
                       .normalized();
    const double ub = t.bound.upper(p, a);
    if (std::isinf(ub)) continue;
    ++inside;
    below_half += ub < 0.5 * t.manip_ref;
    if (ub < w) {
      ++broken;
      worst = std::max(worst, (w - ub) / t.manip_ref);
    }
  }
  INFO("inside the table " << inside << " of " << n << ", bound below half of w_ref at " << below_half
                           << ", broken " << broken << " (worst by " << worst << " of w_ref)");
  CHECK(broken == 0);
  // Not a bound that is everywhere infinite or everywhere the peak: it must say something.
  CHECK(inside > n / 2);
  CHECK(below_half > inside / 10);
}

TEST_CASE("the F3 bound and the palm certificate hold on every YCB candidate, the hierarchy keeps the optimum",
          "[grasp][bound][true_mesh]") {
  const grasp::ManipBound* bound = &table().bound;
  int tested = 0, pruned = 0, checked = 0, axis_checked = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto pts = ycb_points(o);
    if (pts.empty()) continue;
    // Exhaustive checks the bound on every candidate reaching IK, and builds the approaches
    // the certificate would skip to check that each of their candidates collides.
    auto e = plan(pts, o.mass, true, bound, true);
    auto e0 = plan(pts, o.mass, true, nullptr);  // skips what the certificate skips
    auto h = plan(pts, o.mass, false, bound);  // prunes with it
    auto h0 = plan(pts, o.mass, false, nullptr);
    const auto& se = e->job.planner().stats();
    INFO(o.name << ": exhaustive verified " << se.verified << ", collisions " << se.collisions << ", unreachable "
                << se.unreachable << ", F3 below its bound " << se.bound_broken);
    CHECK(se.bound_broken == 0);
    INFO("certified approaches " << se.certified << ", their candidates checked " << se.certificate_checked
                                 << ", not colliding " << se.certificate_broken);
    CHECK(se.certificate_broken == 0);
    checked += se.certificate_checked;
    axis_checked += se.axis_certificate_checked;
    REQUIRE_FALSE(e0->job.planner().grasps().empty());
    CHECK(e0->job.planner().grasps()[0].F == e->job.planner().grasps()[0].F);
    // Some candidates reached IK and were checked (the quick collisions are counted among the
    // collisions but were never verified).
    CHECK(se.verified - (se.collisions - se.quick_collisions) - se.unreachable > 0);
    REQUIRE_FALSE(e->job.planner().grasps().empty());
    REQUIRE_FALSE(h->job.planner().grasps().empty());
    const double fe = e->job.planner().grasps()[0].F, fh = h->job.planner().grasps()[0].F;
    CHECK(fh <= fe * 1.01 + 1e-12);
    CHECK(fh >= fe - 1e-9);
    // The top grasp (whose hold on the true mesh test_grasp_true_mesh judges) is the one found
    // without the bound.
    REQUIRE_FALSE(h0->job.planner().grasps().empty());
    CHECK(fh == Approx(h0->job.planner().grasps()[0].F).margin(1e-9));
    CHECK(h->job.planner().stats().verified <= h0->job.planner().stats().verified);
    // The bound prunes only near the best grasp: with F1's area over the whole contact band (a
    // voxel, as before area_band) it kept 8 candidates of these objects from collision and IK,
    // with half a voxel (the default) none. Its pruning is checked where it has any.
    auto hw = plan(pts, o.mass, false, bound, false, false, 1.0);
    auto hw0 = plan(pts, o.mass, false, nullptr, false, false, 1.0);
    REQUIRE_FALSE(hw->job.planner().grasps().empty());
    REQUIRE_FALSE(hw0->job.planner().grasps().empty());
    CHECK(hw->job.planner().grasps()[0].F == Approx(hw0->job.planner().grasps()[0].F).margin(1e-9));
    pruned += h->job.planner().stats().bounded + hw->job.planner().stats().bounded;
    ++tested;
  }
  if (tested == 0) WARN("SKIPPED: no YCB object found under " << test::data_dir());
  else {
    CHECK(pruned > 0);   // the bound kept some candidates from collision and IK
    CHECK(checked > 0);  // the certificate skipped some candidates, and each was checked
    CHECK(axis_checked > 0);  // so did the palm-axis certificate (a footprint's candidates)
  }
}

TEST_CASE("no YCB candidate is below its seed's or its cells' bound, the hierarchy finds the exhaustive optimum",
          "[grasp][bound][true_mesh]") {
  int tested = 0, line_broken = 0, seeds_h = 0, seeds_e = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto pts = ycb_points(o);
    if (pts.empty()) continue;
    auto e = plan(pts, o.mass, true, nullptr, false, true);
    auto h = plan(pts, o.mass, false, nullptr);
    const auto& se = e->job.planner().stats();
    INFO(o.name << ": candidates checked " << se.bounds_checked << ", below the seed bound " << se.seed_bound_broken
                << ", below a cell bound " << se.cell_bound_broken << ", smallest margin " << se.bound_margin
                << ", below the unturned seed-line value " << se.line_bound_broken);
    CHECK(se.bounds_checked == se.candidates);  // every candidate built was compared
    CHECK(se.bounds_checked > 0);
    CHECK(se.seed_bound_broken == 0);
    CHECK(se.cell_bound_broken == 0);
    CHECK(se.bound_margin >= 0);
    line_broken += se.line_bound_broken;
    REQUIRE_FALSE(e->job.planner().grasps().empty());
    REQUIRE_FALSE(h->job.planner().grasps().empty());
    // Same candidates, same scores, a valid bound: the hierarchy's rank 1 is the optimum.
    CHECK(h->job.planner().grasps()[0].F == e->job.planner().grasps()[0].F);
    seeds_h += h->job.planner().stats().seeds;
    seeds_e += se.seeds;
    ++tested;
  }
  if (tested == 0) WARN("SKIPPED: no YCB object found under " << test::data_dir());
  // The check can see a broken bound: the seed line's F2 without the turn's allowance is above
  // some candidates (the seat does turn the axis), and the check counts them.
  else {
    CHECK(line_broken > 0);
    CHECK(seeds_h < seeds_e);  // and the bounds still prune (objects whose optimum F is above 1 cannot)
  }
}
