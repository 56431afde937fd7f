// hand_collides_quick, the planner's early collision test, may only ever say "collides" where
// hand_collides (libccd and all) says so too: checked on the voxel models of the YCB meshes and
// the built-in objects at random hand poses around them, and it must find a palm buried in a box.
// hand_collides itself, with its cell culls (C spheres in floats, then in doubles, B spheres),
// answers as a test of every voxel with none of them does, at random poses and a micrometre
// either side of where its answer changes (a float cull 0.3 mm too tight fails there; the
// random poses alone did not see 2 mm).
#include <catch2/catch.hpp>
#include <ccd/ccd.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "algo/grasp/hand.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/board_desc.hpp"
#include "tests/grasp/ycb_objects.hpp"

using namespace magpie;

namespace {

const auto& kGripper = emu::kEmulatorBoard.gripper;
constexpr double kDesk = 0.4;

struct Model {
  std::vector<unsigned char> mem = std::vector<unsigned char>(16u << 20);
  Arena arena{"planning", mem.data(), mem.size()};
  grasp::VoxelModel m;
  grasp::Hierarchy h;
};

void build(Model& out, const std::vector<pc::OrientedPoint>& pts) {
  grasp::VoxelParams vp;
  vp.voxel = emu::kEmulatorBoard.voxel_size;
  vp.table_z = kDesk;
  auto m = grasp::build_voxel_model(pts, vp, out.arena);
  REQUIRE(m.ok());
  out.m = *m;
  auto h = grasp::build_hierarchy(out.m, grasp::HierarchyParams{}, out.arena);
  REQUIRE(h.ok());
  out.h = *h;
}

grasp::SampleParams at_desk() {
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.0, kDesk);
  sp.seed = 5;
  return sp;
}

void support_box(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const grasp::Box& b = *static_cast<const grasp::Box*>(obj);
  const Vec3 d(ccdVec3X(dir), ccdVec3Y(dir), ccdVec3Z(dir));
  Vec3 p = b.centre;
  for (int i = 0; i < 3; ++i) p += (b.axes.col(i).dot(d) >= 0 ? 1.0 : -1.0) * b.half[i] * b.axes.col(i);
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

struct Cube {
  Vec3 centre;
  double half;
};

void support_cube(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Cube& c = *static_cast<const Cube*>(obj);
  ccdVec3Set(out, c.centre.x() + (ccdVec3X(dir) >= 0 ? c.half : -c.half),
             c.centre.y() + (ccdVec3Y(dir) >= 0 ? c.half : -c.half),
             c.centre.z() + (ccdVec3Z(dir) >= 0 ? c.half : -c.half));
}

// hand_collides without its culls: a box below the desk top, a box's centre line along the
// approach through a solid cell (every half voxel), or any voxel cube meeting a box by GJK (the
// voxels farther from a box's centre than its half diagonal plus the cube's are skipped).
enum class Hit { none, desk_or_line, voxel };
Hit every_voxel(const std::array<grasp::Box, 3>& boxes, const grasp::VoxelModel& m) {
  for (const grasp::Box& b : boxes) {
    double reach = 0;
    for (int i = 0; i < 3; ++i) reach += std::abs(b.axes(2, i)) * b.half[i];
    if (b.centre.z() - reach < m.table_z) return Hit::desk_or_line;
  }
  for (const grasp::Box& b : boxes) {
    const int n = static_cast<int>(std::floor(2 * b.half.z() / (0.5 * m.h)));
    for (int i = 0; i <= n; ++i)
      if (m.solid(b.centre + (-b.half.z() + i * 0.5 * m.h) * b.axes.col(2))) return Hit::desk_or_line;
  }
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_box;
  ccd.support2 = support_cube;
  ccd.max_iterations = 64;
  ccd.epa_tolerance = 1e-5;
  const double hc = 0.5 * m.h;
  for (const grasp::Box& b : boxes)
    for (const grasp::Voxel& v : m.voxels) {
      const Cube cube{v.p.cast<double>(), hc};
      if ((cube.centre - b.centre).norm() > b.half.norm() + hc * std::sqrt(3.0)) continue;
      if (ccdGJKIntersect(&b, &cube, &ccd)) return Hit::voxel;
    }
  return Hit::none;
}

bool collides_every_voxel(const std::array<grasp::Box, 3>& boxes, const grasp::VoxelModel& m) {
  return every_voxel(boxes, m) != Hit::none;
}

// Random hand poses near the model (centre within 3 cm of its bounds, any orientation, any
// opening) against both tests; returns how many the quick test called a collision.
int check_random_poses(const Model& md, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  const Vec3 lo = md.m.lo - Vec3::Constant(0.03), hi = md.m.hi + Vec3::Constant(0.03);
  int quick = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 c = lo + (hi - lo).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
    Vec3 z(sym(rng), sym(rng), sym(rng)), x(sym(rng), sym(rng), sym(rng));
    if (z.norm() < 0.1) continue;
    z.normalize();
    x = (x - x.dot(z) * z);
    if (x.norm() < 0.1) continue;
    const grasp::HandPose pose{c, x.normalized(), z};
    const double opening = 0.01 + 0.075 * unit(rng);
    const auto boxes = grasp::hand_boxes(kGripper, pose, opening, 0.10);
    const bool full = grasp::hand_collides(boxes, md.m, md.h);
    {
      INFO("pose " << i << ": hand_collides " << full);
      CHECK(full == collides_every_voxel(boxes, md.m));
    }
    // With the board's approach margin (the planner's check of a way in): the jaws twice the margin
    // wider, against the model the hand grown by it and reaching in to `opening` apart. The quick
    // test on the hand as it stands stays exact for it: the same desk test, the same palm axis.
    const double mg = emu::kEmulatorBoard.approach_margin;
    const auto wide = grasp::hand_boxes(kGripper, pose, opening + 2 * mg, 0.10);
    const bool grown = grasp::hand_collides(
        wide, grasp::hand_boxes_for_model(kGripper, pose, opening, opening + 2 * mg, 0.10, mg), md.m, md.h);
    for (int samples : {1, 4, 1000}) {
      const bool q = grasp::hand_collides_quick(boxes, md.m, samples);
      INFO("pose " << i << " palm samples " << samples);
      CHECK((!q || full));
      CHECK((!grasp::hand_collides_quick(wide, md.m, samples) || grown));
      quick += q && samples == 4;
    }
  }
  return quick;
}

}  // namespace

TEST_CASE("the quick collision test never reports a pose hand_collides clears (YCB and built-in models)",
          "[grasp][collision]") {
  int objects = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto mesh = test::load_ycb(o);
    if (!mesh) continue;
    Model md;
    build(md, grasp::sample_mesh(*mesh, at_desk()));
    INFO(o.name);
    const int quick = check_random_poses(md, 400, 17);
    CHECK(quick > 20);  // it does find collisions: the test is not empty
    ++objects;
  }
  for (const char* name : {"box", "can", "bottle"}) {
    auto mesh = mesh::make_builtin(name, 1);
    REQUIRE(mesh.ok());
    Model md;
    build(md, grasp::sample_mesh(*mesh, at_desk()));
    INFO(name);
    CHECK(check_random_poses(md, 400, 29) > 20);
    ++objects;
  }
  CHECK(objects >= 3);
}

// Random poses slid along a random direction to where hand_collides changes its answer (bisected
// to 0.1 um): a micrometre either side, it must still answer as the test of every voxel does
// (the near misses and touches where a cell cull that dropped too much would show). Returns how
// many edges a voxel cube decides (not the desk or a centre line).
int check_edges(const Model& md, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1), sym(-1, 1);
  const Vec3 lo = md.m.lo - Vec3::Constant(0.03), hi = md.m.hi + Vec3::Constant(0.03);
  int edges = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 c = lo + (hi - lo).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
    Vec3 z(sym(rng), sym(rng), sym(rng)), x(sym(rng), sym(rng), sym(rng)), d(sym(rng), sym(rng), sym(rng));
    if (z.norm() < 0.1 || d.norm() < 0.1) continue;
    z.normalize();
    x = (x - x.dot(z) * z);
    if (x.norm() < 0.1) continue;
    d.normalize();
    const double opening = 0.01 + 0.075 * unit(rng);
    auto boxes_at = [&](double t) {
      return grasp::hand_boxes(kGripper, grasp::HandPose{c + t * d, x.normalized(), z}, opening, 0.10);
    };
    auto hits = [&](double t) { return grasp::hand_collides(boxes_at(t), md.m, md.h); };
    double t0 = 0, t1 = 0.15;
    const bool h0 = hits(t0);
    if (h0 == hits(t1)) continue;
    while (t1 - t0 > 1e-7) {
      const double tm = 0.5 * (t0 + t1);
      (hits(tm) == h0 ? t0 : t1) = tm;
    }
    bool by_voxel = false;
    for (double t : {t0 - 1e-6, t1 + 1e-6}) {
      const auto boxes = boxes_at(t);
      const bool full = grasp::hand_collides(boxes, md.m, md.h);
      const Hit ref = every_voxel(boxes, md.m);
      INFO("pose " << i << " at " << t << ": hand_collides " << full);
      CHECK(full == (ref != Hit::none));
      by_voxel |= ref == Hit::voxel;
    }
    edges += by_voxel;
  }
  return edges;
}

TEST_CASE("hand_collides answers as a test of every voxel, also a micrometre from where its answer changes",
          "[grasp][collision]") {
  int objects = 0;
  for (const auto& o : test::kYcbObjects) {
    const auto mesh = test::load_ycb(o);
    if (!mesh) continue;
    Model md;
    build(md, grasp::sample_mesh(*mesh, at_desk()));
    INFO(o.name);
    CHECK(check_edges(md, 200, 41) > 20);
    ++objects;
  }
  auto mesh = mesh::make_builtin("can", 1);
  REQUIRE(mesh.ok());
  Model md;
  build(md, grasp::sample_mesh(*mesh, at_desk()));
  CHECK(check_edges(md, 200, 43) > 20);
  CHECK(objects >= 3);
}

TEST_CASE("the quick collision test finds a palm buried in a box and clears a hand far above it",
          "[grasp][collision]") {
  Model md;
  build(md, grasp::sample_box(0.2, 0.2, 0.1, at_desk()));
  const Vec3 top_centre(0.8, 0.0, kDesk + 0.1);
  // Approaching straight down with the grasp centre 6 cm under the top face: the palm's front,
  // 30 mm behind the centre, is 3 cm inside the box.
  const grasp::HandPose buried{top_centre - Vec3(0, 0, 0.06), Vec3::UnitX(), -Vec3::UnitZ()};
  const auto inside = grasp::hand_boxes(kGripper, buried, 0.05, 0.10);
  CHECK(grasp::hand_collides_quick(inside, md.m, 1));
  CHECK(grasp::hand_collides(inside, md.m, md.h));
  // The same hand 30 cm above the box: neither test sees anything.
  const grasp::HandPose above{top_centre + Vec3(0, 0, 0.30), Vec3::UnitX(), -Vec3::UnitZ()};
  const auto clear = grasp::hand_boxes(kGripper, above, 0.05, 0.10);
  CHECK_FALSE(grasp::hand_collides_quick(clear, md.m, 1000));
  CHECK_FALSE(grasp::hand_collides(clear, md.m, md.h));
  // Beside the box at desk height, the palm low: the desk decides.
  const grasp::HandPose low{Vec3(0.8, 0.3, kDesk + 0.005), Vec3::UnitZ(), Vec3::UnitY()};
  CHECK(grasp::hand_collides_quick(grasp::hand_boxes(kGripper, low, 0.05, 0.10), md.m, 1));
}
