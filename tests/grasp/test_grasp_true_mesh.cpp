// The planner's top grasp, planned on oriented points sampled from a YCB object's TRUE mesh,
// must hold that object in the emulator's physics (grasp_physics: contacts, friction, torsion,
// tilt on the true mesh, not on the planner's voxels). Hierarchical search, 5 mm voxels, the
// emulator board's arm, gripper and base; the masses are the YCB catalogue's.
#include <catch2/catch.hpp>

#include <memory>
#include <string>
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

std::unique_ptr<Planned> plan_on(const mesh::Mesh& m, double mass, std::uint64_t seed) {
  grasp::SampleParams sp;
  sp.at = kAt;
  sp.seed = seed;
  const auto pts = grasp::sample_mesh(m, sp);
  auto p = std::make_unique<Planned>();
  grasp::PlanRequest req;
  req.voxel.voxel = kBoard.voxel_size;
  req.voxel.table_z = kAt.z();
  req.voxel.mass = mass;
  static const double manip_ref = grasp::reference_manipulability(kBoard.arm);
  req.planner.manip_ref = manip_ref;
  REQUIRE(p->job.start(pts, req, {&kBoard.arm, &kBoard.gripper, &kBoard.base}, p->arena).ok());
  REQUIRE(p->job.step(Budget::unlimited()) == StepState::done);
  return p;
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

TEST_CASE("an untouchably wide box gets no grasp on the true-mesh path either", "[grasp][true_mesh]") {
  const mesh::Mesh box = mesh::make_box(Eigen::Vector3f(0.2f, 0.2f, 0.1f), 1, false);
  auto p = plan_on(box, 1.0, 7);
  CHECK(p->job.planner().grasps().empty());
  CHECK(std::string(p->job.planner().reason()).find("opening") != std::string::npos);
}
