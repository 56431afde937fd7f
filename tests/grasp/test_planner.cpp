#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/kinematics/forward.hpp"
#include "boards/emulator/board_desc.hpp"

using namespace magpie;

namespace {

const auto& kBoard = emu::kEmulatorBoard;

struct Planned {
  std::vector<unsigned char> mem = std::vector<unsigned char>(16u << 20);
  Arena arena{"planning", mem.data(), mem.size()};
  std::unique_ptr<grasp::PlanJob> job = std::make_unique<grasp::PlanJob>();
  StepState state = StepState::running;
};

double manip_ref() {
  static const double ref = grasp::reference_manipulability(kBoard.arm);
  return ref;
}

std::unique_ptr<Planned> plan(const std::vector<pc::OrientedPoint>& pts, double table_z, bool exhaustive,
                              Budget budget = Budget::unlimited(), double mass = 0) {
  auto p = std::make_unique<Planned>();
  grasp::PlanRequest req;
  req.voxel.table_z = table_z;
  req.voxel.mass = mass;
  req.planner.exhaustive = exhaustive;
  req.planner.manip_ref = manip_ref();
  const Status s = p->job->start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena);
  REQUIRE(s.ok());
  p->state = p->job->step(budget);
  return p;
}

std::vector<pc::OrientedPoint> box_points(double sx, double sy, double sz) {
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.0, 0.4);
  sp.seed = 3;
  return grasp::sample_box(sx, sy, sz, sp);
}

}  // namespace

TEST_CASE("IK reproduces a reachable flange pose within the limits", "[grasp][ik]") {
  const JointVector q0{0.3, -0.2, -0.8, 0.1, 1.0, 0.2};
  const Pose3 target = kin::flange_pose(kBoard.arm, q0);
  const JointVector seeds[1] = {{0, -0.3, -1.0, 0, 1.3, 0}};
  auto q = grasp::solve_ik(kBoard.arm, target, seeds, grasp::IkParams{});
  REQUIRE(q.ok());
  const Pose3 got = kin::flange_pose(kBoard.arm, *q);
  CHECK((got.translation() - target.translation()).norm() < 1e-3);
  CHECK(Eigen::AngleAxisd(got.linear() * target.linear().transpose()).angle() < 1e-2);
  CHECK(kin::within_limits(kBoard.arm, *q));
  // 3 m away: no solution, an error value.
  Pose3 far = target;
  far.translation() += Vec3(3, 0, 0);
  CHECK(grasp::solve_ik(kBoard.arm, far, seeds, grasp::IkParams{}).error().code == Err::infeasible);
}

TEST_CASE("a 60 mm box is grasped across its 60 mm side, hand frame consistent", "[grasp][planner]") {
  auto p = plan(box_points(0.06, 0.10, 0.15), 0.4, false);
  REQUIRE(p->state == StepState::done);
  const auto gs = p->job->planner().grasps();
  REQUIRE_FALSE(gs.empty());
  const auto& g = gs[0];
  CHECK(std::abs(g.closing.x()) > 0.99);  // across x, the only side that fits 85 mm
  CHECK(g.width == Approx(0.06).margin(0.006));
  CHECK(std::abs(g.approach.dot(g.closing)) < 1e-9);
  CHECK(g.approach.norm() == Approx(1));
  CHECK(g.F == Approx(g.F1 + g.F2 + g.F3).margin(1e-6));
  for (double f : {g.F1, g.F2, g.F3}) CHECK((f >= 0 && f <= 1));
  // Ranked ascending, and the joint solution really puts the flange at the hand.
  for (std::size_t i = 1; i < gs.size(); ++i) CHECK(gs[i - 1].F <= gs[i].F);
  const Pose3 wb = grasp::arm_base_in_world(kBoard.arm, p->job->scene(), g.base);
  const Pose3 flange = wb * kin::flange_pose(kBoard.arm, g.joints);
  const Pose3 want = grasp::flange_from_hand(kBoard.gripper, {g.center, g.closing, g.approach});
  CHECK((flange.translation() - want.translation()).norm() < 2e-3);
  // The base stands in front of the desk (default: edge 0.30 m before the object).
  CHECK(g.base.x <= 0.8 - 0.30 - kBoard.base.radius + 1e-9);
  CHECK(p->arena.high_water() <= (16u << 20));
}

TEST_CASE("hierarchical search finds the exhaustive optimum with fewer evaluations", "[grasp][planner]") {
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.05, 0.4);
  sp.seed = 5;
  for (int shape = 0; shape < 2; ++shape) {
    const auto pts = shape == 0 ? grasp::sample_cylinder(0.033, 0.10, sp) : grasp::sample_box(0.05, 0.07, 0.09, sp);
    auto h = plan(pts, 0.4, false);
    auto e = plan(pts, 0.4, true);
    REQUIRE_FALSE(h->job->planner().grasps().empty());
    REQUIRE_FALSE(e->job->planner().grasps().empty());
    const double fh = h->job->planner().grasps()[0].F, fe = e->job->planner().grasps()[0].F;
    CHECK(fh <= fe * 1.01 + 1e-12);
    CHECK(fh >= fe - 1e-9);  // exhaustive is the optimum
    CHECK(h->job->planner().stats().verified < e->job->planner().stats().verified);
  }
}

TEST_CASE("the seed census records every seed's bound and its best clear and reachable candidates", "[grasp][planner]") {
  const auto pts = box_points(0.06, 0.10, 0.15);
  auto plain = plan(pts, 0.4, true);
  const auto& m = plain->job->model();
  std::vector<grasp::SeedCensus> census(m.voxels.size());
  auto p = std::make_unique<Planned>();
  grasp::PlanRequest req;
  req.voxel.table_z = 0.4;
  req.planner.exhaustive = true;
  req.planner.manip_ref = manip_ref();
  req.planner.census = census;
  REQUIRE(p->job->start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena).ok());
  REQUIRE(p->job->step(Budget::unlimited()) == StepState::done);
  const auto gs = p->job->planner().grasps();
  REQUIRE_FALSE(gs.empty());
  // Recording changes nothing: the same optimum as without the census.
  CHECK(gs[0].F == plain->job->planner().grasps()[0].F);
  int bounded = 0, clear = 0, optimal = 0;
  for (const grasp::SeedCensus& c : census) {
    bounded += std::isfinite(c.bound);
    if (!std::isfinite(c.free_f12)) {
      CHECK_FALSE(std::isfinite(c.best_f));  // reachable implies clear
      continue;
    }
    ++clear;
    CHECK(c.bound <= c.free_f12);     // the seed bound is below its candidates' F1 + F2 ...
    CHECK(c.free_f12 <= c.best_f);    // ... and F adds F3 >= 0
    CHECK(c.best_f >= static_cast<float>(gs[0].F));  // none beats the optimum
    optimal += c.best_f == static_cast<float>(gs[0].F);
  }
  CHECK(bounded == p->job->planner().stats().seeds);  // every generated seed has its entry
  CHECK(clear > 0);
  CHECK(clear < bounded);  // most candidates collide
  CHECK(optimal >= 1);     // the optimum's own seed
  // A census is for exhaustive search, with an entry for every voxel.
  auto q = std::make_unique<Planned>();
  req.planner.census = std::span<grasp::SeedCensus>(census).first(census.size() - 1);
  CHECK_FALSE(q->job->start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, q->arena).ok());
}

TEST_CASE("an untouchably wide box gets no grasp and a reason", "[grasp][planner]") {
  auto p = plan(box_points(0.20, 0.20, 0.10), 0.4, false);
  REQUIRE(p->state == StepState::done);
  CHECK(p->job->planner().grasps().empty());
  CHECK(std::string(p->job->planner().reason()).find("opening") != std::string::npos);
}

TEST_CASE("a box too heavy for every grasp its shape allows gets no grasp, and the reason names the weight", "[grasp][planner]") {
  // The mission re-plans for the mass it weighed in the hand; when nothing holds it, the reason
  // must say the weight is why (it said "every candidate collides with the object or the desk"
  // for the default box weighed at 0.69 kg, whose candidates clear of it were all too weak).
  // 5 kg is 49 N: more than the pads' friction at the gripper's 40 N (2 x 0.5 x 40 N) anywhere.
  const auto pts = box_points(0.06, 0.10, 0.15);
  auto light = plan(pts, 0.4, false);
  REQUIRE(light->state == StepState::done);
  REQUIRE_FALSE(light->job->planner().grasps().empty());
  CHECK(std::string(light->job->planner().reason()).empty());
  auto heavy = plan(pts, 0.4, false, Budget::unlimited(), 5.0);
  REQUIRE(heavy->state == StepState::done);
  CHECK(heavy->job->planner().grasps().empty());
  const grasp::PlanStats& st = heavy->job->planner().stats();
  INFO("candidates " << st.candidates << " weak " << st.weak << " heavy " << st.heavy << " collisions "
                     << st.collisions << " unreachable " << st.unreachable);
  CHECK(st.heavy > 0);
  CHECK(st.heavy <= st.weak);
  CHECK(st.weak < st.candidates);  // others collide: the reason is not the friction alone
  const std::string why = heavy->job->planner().reason();
  INFO(why);
  CHECK(why.find("weight") != std::string::npos);
  CHECK(why.size() <= 80);  // the mission's error line carries it after the mass
  CHECK(light->job->planner().stats().heavy < st.heavy);
}

TEST_CASE("a deadline returns running and the planner resumes to the same answer", "[grasp][planner]") {
  // A fake clock that advances one tick per call: deterministic, no wall time.
  struct Tick {
    static std::uint64_t now(const void* c) { return ++*static_cast<std::uint64_t*>(const_cast<void*>(c)); }
  };
  std::uint64_t t = 0;
  Budget b{Tick::now, &t, 5};
  const auto pts = box_points(0.06, 0.08, 0.12);
  auto p = plan(pts, 0.4, false, b);
  CHECK(p->state == StepState::running);
  int slices = 1;
  while (p->state == StepState::running && slices < 100000) {
    b.deadline_us = t + 50;
    p->state = p->job->step(b);
    ++slices;
  }
  REQUIRE(p->state == StepState::done);
  CHECK(slices > 2);
  auto whole = plan(pts, 0.4, false);
  REQUIRE_FALSE(whole->job->planner().grasps().empty());
  REQUIRE_FALSE(p->job->planner().grasps().empty());
  CHECK(p->job->planner().grasps()[0].F == Approx(whole->job->planner().grasps()[0].F));
}

TEST_CASE("the arm's links are kept off the desk: the test sees a link dip below its top", "[grasp][ik][desk]") {
  const JointVector q{0.3, -0.2, -0.8, 0.1, 1.0, 0.2};
  const Pose3 arm_world = grasp::arm_base_in_world(kBoard.arm, grasp::Scene{}, Pose2{0, 0, 0});
  const kin::LinkFrames f = kin::link_frames(kBoard.arm, q);
  double lowest = 1e9;  // links 2..6: frame origins 1..6
  for (int i = 1; i <= kArmJoints; ++i) lowest = std::min(lowest, (arm_world * f[static_cast<std::size_t>(i)].translation()).z());
  grasp::Scene scene;
  scene.desk_edge_x = -10;  // the desk under the whole arm
  CHECK(grasp::arm_clear_of_desk(kBoard.arm, scene, arm_world, q));  // no desk top given: no test
  scene.desk_top_z = lowest - kBoard.arm.link_radius - scene.link_clearance - 0.002;
  CHECK(grasp::arm_clear_of_desk(kBoard.arm, scene, arm_world, q));
  scene.desk_top_z = lowest - kBoard.arm.link_radius;  // within the link's radius plus the clearance
  CHECK_FALSE(grasp::arm_clear_of_desk(kBoard.arm, scene, arm_world, q));
  scene.desk_edge_x = 10;  // the same height, the desk far in front of the arm
  CHECK(grasp::arm_clear_of_desk(kBoard.arm, scene, arm_world, q));
}

TEST_CASE("planned grasps of a low box keep the arm clear of the desk", "[grasp][planner][desk]") {
  // 40 mm tall on the desk: grasps from the side bring the wrist down to the desk top.
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.0, 0.4);
  sp.seed = 5;
  auto p = plan(grasp::sample_box(0.05, 0.12, 0.04, sp), 0.4, false);
  REQUIRE(p->state == StepState::done);
  const auto gs = p->job->planner().grasps();
  REQUIRE_FALSE(gs.empty());
  grasp::Scene scene = p->job->scene();
  scene.desk_top_z = 0.4;
  for (const auto& g : gs) {
    const Pose3 wb = grasp::arm_base_in_world(kBoard.arm, scene, g.base);
    CHECK(grasp::arm_clear_of_desk(kBoard.arm, scene, wb, g.joints));
  }
}

TEST_CASE("a box turned off the voxel grid is grasped across its narrow side, the fingers clear of its voxels",
          "[grasp][planner][clearance]") {
  // The fingers open beyond the contacts by more than a contact voxel's cube reaches along the
  // closing axis: half a voxel along a grid axis, up to 0.87 of one along a cube diagonal. With
  // 0.6 voxel for every axis the contact voxels' own cubes reached into the fingers of a hand
  // closing at 45-60 degrees to the grid, and such a box got no grasp across its narrow side.
  for (double yaw_deg : {0.0, 30.0, 45.0, 60.0}) {
    INFO("yaw " << yaw_deg << " degrees");
    grasp::SampleParams sp;
    sp.at = Vec3(0.8, 0.0, 0.4);
    sp.seed = 7;
    auto pts = grasp::sample_box(0.05, 0.12, 0.10, sp);
    const Eigen::Matrix3f r = Eigen::AngleAxisf(static_cast<float>(deg2rad(yaw_deg)), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    for (auto& q : pts) {
      const Eigen::Vector3f p = r * Eigen::Vector3f(q.x - 0.8f, q.y, q.z) + Eigen::Vector3f(0.8f, 0, 0);
      const Eigen::Vector3f n = r * Eigen::Vector3f(q.nx, q.ny, q.nz);
      q.x = p.x(), q.y = p.y(), q.z = p.z(), q.nx = n.x(), q.ny = n.y(), q.nz = n.z();
    }
    auto e = plan(pts, 0.4, true);
    REQUIRE(e->state == StepState::done);
    const auto gs = e->job->planner().grasps();
    REQUIRE_FALSE(gs.empty());
    // Across the 50 mm side (the 120 mm one does not fit 85 mm, the 100 mm height neither).
    const Vec3 narrow = r.cast<double>() * Vec3::UnitX();
    CHECK(std::abs(gs[0].closing.dot(narrow)) > 0.97);
    CHECK(gs[0].width == Approx(0.05).margin(0.006));
    // The hand as the planner checked it: open by the width and the clearance each side, which
    // at this yaw is more than the cube's reach along the closing axis.
    const Vec3 x = gs[0].closing;
    const double reach = 0.5 * kBoard.voxel_size * (std::abs(x.x()) + std::abs(x.y()) + std::abs(x.z()));
    CHECK(grasp::finger_clearance(kBoard.voxel_size, x) > reach);
    CHECK(grasp::finger_clearance(kBoard.voxel_size, x) >= 0.6 * kBoard.voxel_size);
    const auto boxes = grasp::hand_boxes(kBoard.gripper, {gs[0].center, gs[0].closing, gs[0].approach},
                                         gs[0].width + 2 * grasp::finger_clearance(kBoard.voxel_size, x), 0.10);
    CHECK_FALSE(grasp::hand_collides(boxes, e->job->model(), e->job->hierarchy()));
  }
}

TEST_CASE("a lid's rim under the top of the pads is a small pressed area, not a full pad", "[grasp][planner][contact]") {
  // A 50 x 100 x 70 mm body under a rim 2.5 mm proud of it on every side, 8 mm tall: the rim is
  // within a voxel of the pads' extreme but the body below it is 2.5 mm back, beyond what a pad
  // presses. Grasps closing across the 50 mm whose pads reach the rim press the rim only: F1
  // counts the voxels within area_band (half a voxel) of the extreme. With the area counted
  // over the whole contact band (a voxel) such grasps had a full pad.
  std::vector<pc::OrientedPoint> pts;
  std::uint64_t state = 12345;
  auto uniform = [&] {  // deterministic, [0, 1)
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  const Vec3 at(0.8, 0.0, 0.4);
  auto face = [&](const Vec3& c, const Vec3& n, const Vec3& u, const Vec3& v, double su, double sv) {
    const int nu = static_cast<int>(su / 0.002), nv = static_cast<int>(sv / 0.002);
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j) {
        const Vec3 p = at + c + ((i + uniform()) / nu - 0.5) * su * u + ((j + uniform()) / nv - 0.5) * sv * v;
        pts.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()),
                       static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z())});
      }
  };
  const double bx = 0.025, by = 0.05, bh = 0.07, rx = 0.0275, ry = 0.0525, rh = 0.008;
  for (double s : {-1.0, 1.0}) {
    face({s * bx, 0, bh / 2}, {s, 0, 0}, Vec3::UnitY(), Vec3::UnitZ(), 2 * by, bh);
    face({0, s * by, bh / 2}, {0, s, 0}, Vec3::UnitX(), Vec3::UnitZ(), 2 * bx, bh);
    face({s * rx, 0, bh + rh / 2}, {s, 0, 0}, Vec3::UnitY(), Vec3::UnitZ(), 2 * ry, rh);
    face({0, s * ry, bh + rh / 2}, {0, s, 0}, Vec3::UnitX(), Vec3::UnitZ(), 2 * rx, rh);
  }
  face({0, 0, bh + rh}, Vec3::UnitZ(), Vec3::UnitX(), Vec3::UnitY(), 2 * rx, 2 * ry);
  auto plan_with = [&](double area_band) {
    auto p = std::make_unique<Planned>();
    grasp::PlanRequest req;
    req.voxel.table_z = 0.4;
    req.planner.exhaustive = true;
    req.planner.manip_ref = manip_ref();
    req.planner.top_k = 16;
    req.planner.nms_distance = 0.004;
    req.planner.area_band = area_band;
    REQUIRE(p->job->start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena).ok());
    p->state = p->job->step(Budget::unlimited());
    REQUIRE(p->state == StepState::done);
    return p;
  };
  // Grasps across the 50 mm side whose pads reach the rim (their top edge above its lower edge)
  // and 15 mm below it.
  auto on_rim = [&](const grasp::Grasp& g) {
    const double half = 0.5 * kBoard.gripper.pad_length;
    const double top = g.center.z() + half * std::abs(g.approach.z()), bottom = g.center.z() - half * std::abs(g.approach.z());
    return std::abs(g.closing.x()) > 0.97 && std::abs(g.approach.z()) > 0.9 && top > at.z() + bh + 0.002 &&
           bottom < at.z() + bh - 0.015;
  };
  auto pressed = plan_with(0.5), whole = plan_with(1.0);
  int rim_pressed = 0, rim_whole = 0;
  for (const auto& g : pressed->job->planner().grasps())
    if (on_rim(g)) {
      ++rim_pressed;
      INFO("rim grasp at z " << g.center.z() << " F1 " << g.F1);
      CHECK(g.F1 >= 0.5);
    }
  for (const auto& g : whole->job->planner().grasps())
    if (on_rim(g)) {
      ++rim_whole;
      INFO("rim grasp (whole band) at z " << g.center.z() << " F1 " << g.F1);
      CHECK(g.F1 < 0.2);  // the test's own sensitivity: the whole band sees a full pad there
    }
  // With the whole band rim grasps rank among the best 16 as full pads; with half a voxel they
  // press a small area, and fewer (here none) of them rank there.
  CHECK(rim_whole > 0);
  CHECK(rim_pressed < rim_whole);
  // Grasps on the body alone keep their full pads.
  for (const auto& g : pressed->job->planner().grasps())
    if (std::abs(g.closing.x()) > 0.97 && g.center.z() + 0.5 * kBoard.gripper.pad_length < at.z() + bh - 0.005)
      CHECK(g.F1 < 0.2);
}
