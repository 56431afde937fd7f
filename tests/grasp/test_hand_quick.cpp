// hand_collides_quick, the planner's early collision test, may only ever say "collides" where
// hand_collides (libccd and all) says so too: checked on the voxel models of the YCB meshes and
// the built-in objects at random hand poses around them, and it must find a palm buried in a box.
#include <catch2/catch.hpp>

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
    const auto boxes = grasp::hand_boxes(kGripper, pose, 0.01 + 0.075 * unit(rng), 0.10);
    const bool full = grasp::hand_collides(boxes, md.m, md.h);
    for (int samples : {1, 4, 1000}) {
      const bool q = grasp::hand_collides_quick(boxes, md.m, samples);
      INFO("pose " << i << " palm samples " << samples);
      CHECK((!q || full));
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
