#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "algo/grasp/hierarchy.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/grasp/voxel_model.hpp"

using namespace magpie;

namespace {
struct ArenaBuf {
  std::vector<unsigned char> mem;
  Arena arena;
  explicit ArenaBuf(std::size_t n) : mem(n), arena("planning", mem.data(), n) {}
};
}  // namespace

TEST_CASE("box voxel model: normals, filled volume and centre of mass", "[grasp][voxel]") {
  grasp::SampleParams sp;
  sp.at = Vec3(0.5, 0.1, 0.4);
  const auto pts = grasp::sample_box(0.06, 0.10, 0.15, sp);
  ArenaBuf a(16u << 20);
  grasp::VoxelParams vp;
  vp.table_z = 0.4;
  vp.density = 1000;
  auto m = grasp::build_voxel_model(pts, vp, a.arena);
  REQUIRE(m.ok());
  CHECK(m->voxels.size() > 1000);
  // The top face's voxels point up.
  int top = 0, top_up = 0;
  for (const auto& v : m->voxels)
    if (v.p.z() > 0.4 + 0.15 - 0.002 && std::abs(v.p.x() - 0.5) < 0.02 && std::abs(v.p.y() - 0.1) < 0.03) {
      ++top;
      top_up += v.n.z() > 0.95f;
    }
  REQUIRE(top > 10);
  CHECK(top_up == top);
  // Filled: volume within 20% of 0.06*0.10*0.15 (voxels on the surface count whole).
  const double v_true = 0.06 * 0.10 * 0.15;
  CHECK(m->mass.volume == Approx(v_true).epsilon(0.2));
  CHECK(m->mass.mass == Approx(1000 * m->mass.volume));
  CHECK(m->mass.com.x() == Approx(0.5).margin(0.003));
  CHECK(m->mass.com.y() == Approx(0.1).margin(0.003));
  CHECK(m->mass.com.z() == Approx(0.4 + 0.075).margin(0.004));
  // Inertia about z of a box: m (a^2 + b^2) / 12.
  CHECK(m->mass.inertia(2, 2) == Approx(m->mass.mass * (0.06 * 0.06 + 0.1 * 0.1) / 12).epsilon(0.15));
  CHECK(m->solid(Vec3(0.5, 0.1, 0.45)));
  CHECK_FALSE(m->solid(Vec3(0.5, 0.2, 0.45)));
}

TEST_CASE("voxel normals survive a few flipped point normals", "[grasp][voxel]") {
  grasp::SampleParams sp;
  sp.flipped = 0.05;  // "a few": a 2-point voxel with one flipped is a coin toss by nature
  sp.seed = 7;
  const auto pts = grasp::sample_cylinder(0.033, 0.10, sp);
  ArenaBuf a(16u << 20);
  auto m = grasp::build_voxel_model(pts, grasp::VoxelParams{}, a.arena);
  REQUIRE(m.ok());
  int side = 0, good = 0;
  for (const auto& v : m->voxels) {
    if (v.p.z() < 0.01 || v.p.z() > 0.09) continue;
    const Eigen::Vector3f radial = Eigen::Vector3f(v.p.x(), v.p.y(), 0).normalized();
    ++side;
    good += v.n.dot(radial) > 0.9f;
  }
  REQUIRE(side > 100);
  CHECK(good >= side * 97 / 100);
}

TEST_CASE("bad point input gives error values, a small arena names itself", "[grasp][voxel]") {
  ArenaBuf a(16u << 20);
  CHECK(grasp::build_voxel_model({}, grasp::VoxelParams{}, a.arena).error().code == Err::bad_argument);
  std::vector<pc::OrientedPoint> pts(10);
  for (auto& p : pts) p.nz = 1;
  pts[3].x = std::nanf("");
  CHECK(grasp::build_voxel_model(pts, grasp::VoxelParams{}, a.arena).error().code == Err::corrupt_data);
  pts[3].x = 0;
  pts[4].nz = 0;
  CHECK(grasp::build_voxel_model(pts, grasp::VoxelParams{}, a.arena).error().code == Err::corrupt_data);

  grasp::SampleParams sp;
  const auto box = grasp::sample_box(0.06, 0.06, 0.1, sp);
  ArenaBuf tiny(20000);
  auto r = grasp::build_voxel_model(box, grasp::VoxelParams{}, tiny.arena);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == Err::pool_exhausted);
  CHECK(std::string(r.error().text).find("planning") != std::string::npos);
}

TEST_CASE("hierarchy: every A voxel in exactly one B and C cell, flat faces are kept", "[grasp][hierarchy]") {
  grasp::SampleParams sp;
  const auto pts = grasp::sample_box(0.06, 0.08, 0.12, sp);
  ArenaBuf a(16u << 20);
  auto m = grasp::build_voxel_model(pts, grasp::VoxelParams{}, a.arena);
  REQUIRE(m.ok());
  auto h = grasp::build_hierarchy(*m, grasp::HierarchyParams{}, a.arena);
  REQUIRE(h.ok());
  std::vector<int> seen(m->voxels.size(), 0);
  std::int32_t next = 0;
  for (const auto& c : h->c) {
    CHECK(c.a_first == next);
    std::int32_t bnext = c.a_first;
    for (std::int32_t b = c.first; b < c.first + c.count; ++b) {
      CHECK(h->b[b].a_first == bnext);
      bnext += h->b[b].a_count;
      for (std::int32_t i = h->b[b].a_first; i < h->b[b].a_first + h->b[b].a_count; ++i) {
        ++seen[h->order[i]];
        // The bounding sphere and cone really bound the members.
        const auto& v = m->voxels[h->order[i]];
        CHECK((v.p - h->b[b].centre).norm() <= h->b[b].radius + 1e-6f);
        CHECK(std::acos(std::min(1.0f, v.n.dot(h->b[b].normal))) <= h->b[b].cone + 1e-3f);
      }
    }
    CHECK(bnext == c.a_first + c.a_count);
    next += c.a_count;
  }
  CHECK(next == static_cast<std::int32_t>(m->voxels.size()));
  for (int s : seen) CHECK(s == 1);
  CHECK(h->kept_b > static_cast<int>(h->b.size()) / 2);
  CHECK(h->kept_c > 0);
  CHECK(h->kept_c <= static_cast<int>(h->c.size()));
}

TEST_CASE("solid counts say a box of cells is all solid exactly when every cell in it is", "[grasp][voxel]") {
  // A box and a cylinder (flat and curved faces, the desk closing the bottom): random cell boxes,
  // some reaching past the grid (outside there), against a look at every cell.
  grasp::SampleParams sp;
  sp.at = Vec3(0.5, 0.1, 0.4);
  std::mt19937 rng(5);  // fixed: the same boxes every run
  for (const auto& pts : {grasp::sample_box(0.06, 0.10, 0.15, sp), grasp::sample_cylinder(0.033, 0.10, sp)}) {
    ArenaBuf a(16u << 20);
    grasp::VoxelParams vp;
    vp.table_z = 0.4;
    auto m = grasp::build_voxel_model(pts, vp, a.arena);
    REQUIRE(m.ok());
    std::vector<std::int32_t> mem(grasp::SolidCount::size(*m));
    grasp::SolidCount count;
    count.build(*m, mem);
    int wrong = 0, all = 0, tested = 0;
    for (int t = 0; t < 20000; ++t) {
      const int r = std::uniform_int_distribution<int>(0, t % 2 ? 1 : 4)(rng);  // small boxes too, else few are solid
      const Eigen::Vector3i lo(std::uniform_int_distribution<int>(-1, m->nx)(rng),
                               std::uniform_int_distribution<int>(-1, m->ny)(rng),
                               std::uniform_int_distribution<int>(-1, m->nz)(rng));
      const Eigen::Vector3i hi = lo + Eigen::Vector3i(std::uniform_int_distribution<int>(0, r)(rng),
                                                      std::uniform_int_distribution<int>(0, r)(rng),
                                                      std::uniform_int_distribution<int>(0, r)(rng));
      bool want = true;
      for (int z = lo.z(); z <= hi.z(); ++z)
        for (int y = lo.y(); y <= hi.y(); ++y)
          for (int x = lo.x(); x <= hi.x(); ++x) want = want && m->at(x, y, z) != grasp::kOutside;
      wrong += count.all_solid(lo, hi) != want;
      all += want;
      ++tested;
    }
    INFO(tested << " boxes, " << all << " all solid");
    CHECK(wrong == 0);
    CHECK(all > 500);  // the test sees solid boxes, not only mixed ones
    CHECK(all < tested - 500);
  }
}
