// The planner's top grasp, planned on oriented points sampled from a YCB object's TRUE mesh,
// must hold that object in the emulator's physics (grasp_physics: contacts, friction, torsion,
// tilt on the true mesh, not on the planner's voxels). Hierarchical search, 5 mm voxels, the
// emulator board's arm, gripper and base; the masses are the YCB catalogue's.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mesh.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/grasp_physics.hpp"
#include "tests/grasp/ycb_objects.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

const auto& kBoard = emu::kEmulatorBoard;
const Vec3 kAt(0.8, 0.0, 0.4);  // where the object stands: desk top at z = 0.4

struct Planned {
  std::vector<unsigned char> mem = std::vector<unsigned char>(16u << 20);
  Arena arena{"planning", mem.data(), mem.size()};
  grasp::PlanJob job;
};

std::unique_ptr<Planned> plan_points(const std::vector<pc::OrientedPoint>& pts, double mass, double pull = 0,
                                     grasp::SeedScope scope = grasp::SeedScope::all, bool exhaustive = false,
                                     double margin = kBoard.approach_margin) {
  auto p = std::make_unique<Planned>();
  grasp::PlanRequest req;
  req.voxel.voxel = kBoard.voxel_size;
  req.voxel.table_z = kAt.z();
  req.voxel.mass = mass;
  static const double manip_ref = grasp::reference_manipulability(kBoard.arm);
  req.planner.manip_ref = manip_ref;
  req.planner.approach_margin = margin;  // the board's by default, as the firmware plans
  req.planner.pull = pull;  // along +x (the default pull_dir), checked at +-30 degrees
  req.planner.scope = scope;
  req.planner.exhaustive = exhaustive;
  REQUIRE(p->job.start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena).ok());
  REQUIRE(p->job.step(Budget::unlimited()) == StepState::done);
  return p;
}

std::unique_ptr<Planned> plan_on(const mesh::Mesh& m, double mass, std::uint64_t seed, double pull = 0,
                                 grasp::SeedScope scope = grasp::SeedScope::all, bool exhaustive = false) {
  grasp::SampleParams sp;
  sp.at = kAt;
  sp.seed = seed;
  return plan_points(grasp::sample_mesh(m, sp), mass, pull, scope, exhaustive);
}

// Where sample_mesh put the mesh: lowest vertex on the desk, x/y centre at kAt.
Pose3 placement(const mesh::Mesh& m) {
  Eigen::Vector3f lo = m.vertices[0], hi = m.vertices[0];
  for (const auto& v : m.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  Pose3 t = Pose3::Identity();
  t.translation() = kAt - Vec3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
  return t;
}

}  // namespace

TEST_CASE("the top grasp planned on each YCB object holds it on the true mesh", "[grasp][true_mesh]") {
  // Every shared object fits the hand somewhere, so every one must get a grasp that holds.
  int judged = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto m = test::load_ycb(o);
    if (!m) continue;
    // Two samplings (as two modeling runs would give): the verdict must not hang on luck.
    for (std::uint64_t seed : {7u, 11u}) {
    auto p = plan_on(*m, o.mass, seed);
    const auto gs = p->job.planner().grasps();
    INFO(o.name << " sampling seed " << seed << ": " << p->job.planner().reason());
    REQUIRE_FALSE(gs.empty());
    const emu::HandPose hand{gs[0].center, gs[0].approach, gs[0].closing};
    const emu::GraspVerdict v = emu::judge_grasp(*m, placement(*m), hand, kBoard.gripper, o.mass);
    INFO(o.name << " F=" << gs[0].F << " verdict " << emu::grasp_reason_name(v.reason) << " axis torque "
                << v.axis_torque << " of " << v.torsion_capacity << " N m, tilt " << v.tilt_torque << " of "
                << v.tilt_capacity << ", tangential " << v.tangential_load << " of " << v.friction_capacity);
    CHECK(v.holds);
    }
    ++judged;
  }
  if (judged == 0) WARN("SKIPPED: no YCB object found under " << test::data_dir());
}

TEST_CASE("the paper's seed scope builds only the kept cells' seeds and never beats the exact optimum",
          "[grasp][true_mesh][scope]") {
  // Banana and cracker box: the kept C cells lose the banana's optimum (a curved end; the
  // cracker box's edge too while F1 counted the whole contact band, not since area_band), the
  // kept B cells keep both (see bench_grasp --scope).
  int planned = 0;
  for (const auto& o : test::kYcbObjects) {
    if (std::string(o.name) != "011_banana" && std::string(o.name) != "003_cracker_box") continue;
    const auto m = test::load_ycb(o);
    if (!m) continue;
    auto exh = plan_on(*m, o.mass, 11, 0, grasp::SeedScope::all, true);
    auto all = plan_on(*m, o.mass, 11);
    REQUIRE_FALSE(exh->job.planner().grasps().empty());
    REQUIRE_FALSE(all->job.planner().grasps().empty());
    const double optimum = exh->job.planner().grasps()[0].F;
    CHECK(all->job.planner().grasps()[0].F == optimum);  // the default scope is exact
    const grasp::Hierarchy& h = all->job.hierarchy();
    int in_kept_c = 0, in_kept_b = 0, in_both = 0;
    for (const grasp::Cell& c : h.c) {
      in_kept_c += c.kept ? c.a_count : 0;
      for (std::int32_t b = c.first; b < c.first + c.count; ++b) {
        in_kept_b += h.b[b].kept ? h.b[b].a_count : 0;
        in_both += c.kept && h.b[b].kept ? h.b[b].a_count : 0;
      }
    }
    const std::pair<grasp::SeedScope, int> scopes[] = {
        {grasp::SeedScope::kept_c, in_kept_c}, {grasp::SeedScope::kept_b, in_kept_b}, {grasp::SeedScope::kept_c_and_b, in_both}};
    double kept_b_best = 0;
    for (const auto& [scope, held] : scopes) {
      auto p = plan_on(*m, o.mass, 11, 0, scope);
      INFO(o.name << " scope " << int(scope) << ": seeds " << p->job.planner().stats().seeds << " of " << held);
      CHECK(p->job.planner().stats().seeds <= held);
      CHECK(p->job.planner().stats().seeds < all->job.planner().stats().seeds);
      const auto gs = p->job.planner().grasps();
      if (!gs.empty()) CHECK(gs[0].F >= optimum - 1e-9);  // a subset of the seeds cannot do better
      if (scope == grasp::SeedScope::kept_c) {
        REQUIRE_FALSE(gs.empty());
        // measured: the kept C cells miss the banana's optimum
        if (std::string(o.name) == "011_banana") CHECK(gs[0].F > optimum * 1.01);
      }
      if (scope == grasp::SeedScope::kept_b && !gs.empty()) kept_b_best = gs[0].F;
    }
    CHECK(kept_b_best == optimum);
    ++planned;
  }
  if (planned == 0) WARN("SKIPPED: neither the banana nor the cracker box found under " << test::data_dir());
}

TEST_CASE("an untouchably wide box gets no grasp on the true-mesh path either", "[grasp][true_mesh]") {
  const mesh::Mesh box = mesh::make_box(Eigen::Vector3f(0.2f, 0.2f, 0.1f), 1, false);
  auto p = plan_on(box, 1.0, 7);
  CHECK(p->job.planner().grasps().empty());
  CHECK(std::string(p->job.planner().reason()).find("opening") != std::string::npos);
}

TEST_CASE("asked to resist the person's pull, the planner gives a grasp that the pull does not twist out",
          "[grasp][true_mesh][handover]") {
  // A tall box like the cracker box (66 mm across, 210 mm tall): planned for gravity alone the
  // best grasps pinch its top edge, 9 cm above the centre of mass, where a 5 N tug across the
  // grasp axis twists it out of the pads (the emulator's person pulls so at handover).
  const mesh::Mesh box = mesh::make_box(Eigen::Vector3f(0.10f, 0.066f, 0.21f), 3, false);
  const double mass = 0.41, pull = 5.0;
  auto verdict = [&](const grasp::Grasp& g, double angle_deg) {
    emu::GraspLoad load;
    load.external = pull * Vec3(std::cos(deg2rad(angle_deg)), std::sin(deg2rad(angle_deg)), 0);
    const emu::HandPose hand{g.center, g.approach, g.closing};
    return emu::judge_grasp(box, placement(box), hand, kBoard.gripper, mass, emu::kDefaultMu, emu::kDefaultGripForce, load);
  };
  auto gravity_only = plan_on(box, mass, 7);
  const auto g0 = gravity_only->job.planner().grasps();
  REQUIRE_FALSE(g0.empty());
  const emu::GraspVerdict v0 = verdict(g0[0], 0);
  INFO("gravity-only plan: centre z " << g0[0].center.z() << ", under the pull " << emu::grasp_reason_name(v0.reason)
                                      << " axis torque " << v0.axis_torque << " of " << v0.torsion_capacity);
  CHECK_FALSE(v0.holds);  // the case the pull is for
  auto with_pull = plan_on(box, mass, 7, pull);
  const auto g1 = with_pull->job.planner().grasps();
  INFO("with the pull: " << g1.size() << " grasps; " << with_pull->job.planner().reason());
  REQUIRE_FALSE(g1.empty());
  for (double angle : {-30.0, 0.0, 30.0}) {
    const emu::GraspVerdict v = verdict(g1[0], angle);
    INFO("pull at " << angle << " deg: centre z " << g1[0].center.z() << " " << emu::grasp_reason_name(v.reason)
                    << " axis torque " << v.axis_torque << " of " << v.torsion_capacity << ", tilt " << v.tilt_torque
                    << " of " << v.tilt_capacity);
    CHECK(v.holds);
  }
  // And it still holds the box against gravity alone.
  const emu::HandPose hand{g1[0].center, g1[0].approach, g1[0].closing};
  CHECK(emu::judge_grasp(box, placement(box), hand, kBoard.gripper, mass).holds);
}

TEST_CASE("on a model lying inside the true surface the jaws' way in at their approach opening keeps off the true mesh",
          "[grasp][true_mesh][margin]") {
  // A modelled surface lies inside the true one by a millimetre or more (the YCB banana's mission
  // model 1-3.6 mm at p90). Points sampled from each YCB mesh are moved inward along their normal
  // by kInward; every planned grasp's hand, its jaws at approach_opening (as the mission opens
  // them), is walked in along its approach from the pre-grasp every 5 mm and judged against the
  // TRUE mesh by the emulator's physics: no finger or palm may meet it on the way or at the grasp.
  // Measured over samplings 7 and 11 with the handover pull, every grasp of each plan (48 with the
  // 2 mm margin, 49 without): none meets the true mesh 1.5 mm out, with the margin or without (the
  // fingers' clearance alone is 3.0-4.4 mm off the contact voxels' means); 3 mm out one does, the
  // apple's third at the grasp pose, either way (and a plan with no grasp). So this holds the
  // approach opening to the true shape; the banana's mission (test_mission) is what failed when
  // the jaws came in fully open.
  constexpr double kInward = 0.0015;
  const double margin = kBoard.approach_margin;
  int objects = 0, judged = 0, met = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto m = test::load_ycb(o);
    if (!m) continue;
    grasp::SampleParams sp;
    sp.at = kAt;
    sp.seed = 7;
    auto pts = grasp::sample_mesh(*m, sp);
    for (auto& q : pts) {
      q.x -= static_cast<float>(kInward) * q.nx;
      q.y -= static_cast<float>(kInward) * q.ny;
      q.z -= static_cast<float>(kInward) * q.nz;
    }
    auto p = plan_points(pts, o.mass, 0, grasp::SeedScope::all, false, margin);
    const auto gs = p->job.planner().grasps();
    // (The drill's points moved inward get no grasp: nothing to judge there.)
    if (gs.empty()) UNSCOPED_INFO(o.name << ": no grasp (" << p->job.planner().reason() << ")");
    emu::GraspPhysics physics;
    physics.reserve(*m);
    const Pose3 obj = placement(*m);
    for (std::size_t r = 0; r < gs.size(); ++r) {
      const grasp::Grasp& g = gs[r];
      const double opening = grasp::approach_opening(kBoard.gripper, kBoard.voxel_size, g.closing, g.width, margin);
      for (int k = 0; k <= 20; ++k) {
        const double back = 0.005 * k;
        const emu::HandPose hand{g.center - back * g.approach, g.approach, g.closing};
        physics.place(*m, obj, emu::hand_to_world(hand));
        const bool hit = physics.hand_collides(kBoard.gripper, -0.5 * opening, 0.5 * opening, 0.0);
        if (hit) {
          UNSCOPED_INFO(o.name << " grasp " << r + 1 << " (F " << g.F << ", width " << g.width * 1000 << " mm, opening "
                               << opening * 1000 << " mm) meets the true mesh " << back * 1000 << " mm back");
          ++met;
          break;
        }
      }
      ++judged;
    }
    ++objects;
  }
  if (objects == 0) WARN("SKIPPED: no YCB object found under " << test::data_dir());
  INFO(judged << " grasps judged on " << objects << " objects");
  CHECK(judged >= 2 * objects);  // the planned grasps, not a plan or two, were judged
  CHECK(met == 0);
}
