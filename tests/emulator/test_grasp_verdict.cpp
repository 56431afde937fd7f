// The grasp judge against exact shapes (known widths, patches, torques) and the issue's
// targets on the real YCB 003_cracker_box scan.
#include <catch2/catch.hpp>
#include <cmath>

#include "algo/mesh/mesh.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/grasp_physics.hpp"
#include "tests/emulator/mesh_test_shapes.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;
using namespace magpie::emu;

namespace {

const GripperModel& gripper() { return kEmulatorBoard.gripper; }

HandPose top_grasp(double x, double y, double z, const Vec3& closing = Vec3(1, 0, 0)) {
  HandPose h;
  h.center = Vec3(x, y, z);
  h.approach = Vec3(0, 0, -1);
  h.closing = closing;
  return h;
}

// Mean distance of a w x h rectangle from its centre, by a fine independent midpoint sum.
double rect_mean_radius(double w, double h) {
  const int n = 400;
  double s = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) s += std::hypot((i + 0.5) / n * w - 0.5 * w, (j + 0.5) / n * h - 0.5 * h);
  return s / (n * n);
}

// A 60 x 100 x 150 mm box standing on z = 0, centred on x = y = 0 (centre of mass at z = 75 mm).
mesh::Mesh test_box() { return test::box_mesh({-0.03f, -0.05f, 0.0f}, {0.03f, 0.05f, 0.15f}); }

}  // namespace

TEST_CASE("hand frame follows the planner convention", "[grasp_verdict]") {
  HandPose h = top_grasp(0.1, 0.2, 0.3, Vec3(1, 0, 0.2));  // closing not orthogonal: re-orthogonalised
  const Pose3 t = hand_to_world(h);
  CHECK(t.linear().col(2).isApprox(Vec3(0, 0, -1)));
  CHECK(t.linear().col(0).isApprox(Vec3(1, 0, 0)));
  CHECK(t.linear().col(1).isApprox(Vec3(0, 0, -1).cross(Vec3(1, 0, 0))));
  CHECK(t.translation().isApprox(Vec3(0.1, 0.2, 0.3)));
  CHECK(hand_pose_of(t).closing.isApprox(Vec3(1, 0, 0)));
}

TEST_CASE("exact box: centred grasp closes to the box width with full pad patches", "[grasp_verdict]") {
  const mesh::Mesh box = test_box();
  const double mass = 0.5, g = 9.81;
  const GraspVerdict v = judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.13), gripper(), mass, 0.5, 40.0);
  CHECK(v.reason == GraspReason::holds);
  CHECK(v.holds);
  CHECK(v.closes);
  CHECK(v.width == Approx(0.060).margin(1e-9));
  const double pad_area = gripper().pad_length * gripper().pad_width;
  for (const auto& p : v.pads) {
    CHECK(p.touching);
    CHECK(p.area == Approx(pad_area).epsilon(1e-6));
    CHECK(p.mean_radius == Approx(rect_mean_radius(gripper().pad_width, gripper().pad_length)).epsilon(2e-3));
  }
  CHECK(v.pads[0].face_x == Approx(-0.03).margin(1e-9));
  CHECK(v.pads[1].face_x == Approx(0.03).margin(1e-9));
  CHECK(v.tangential_load == Approx(mass * g).epsilon(1e-9));
  CHECK(v.friction_capacity == Approx(40.0));
  CHECK(v.axis_torque == Approx(0).margin(1e-9));
  CHECK(v.torsion_capacity == Approx(0.5 * 40.0 * 2 * v.pads[0].mean_radius).epsilon(1e-9));
}

TEST_CASE("exact box: gravity torque about the grasp axis is m g times the offset", "[grasp_verdict]") {
  const mesh::Mesh box = test_box();
  const double mass = 0.5;
  for (double dy : {0.01, 0.02, 0.03}) {
    const GraspVerdict v = judge_grasp(box, Pose3::Identity(), top_grasp(0, dy, 0.13), gripper(), mass);
    REQUIRE(v.closes);
    CHECK(v.axis_torque == Approx(mass * 9.81 * dy).epsilon(1e-6));
    CHECK(v.torque_margin < v.torsion_capacity);
  }
  // Heavier at the same offset slips by rotation; torque margin negative exactly then.
  const GraspVerdict heavy = judge_grasp(box, Pose3::Identity(), top_grasp(0, 0.035, 0.13), gripper(), 1.5);
  CHECK(heavy.reason == GraspReason::slips_rotation);
  CHECK(heavy.torque_margin < 0);
  CHECK_FALSE(heavy.holds);
}

TEST_CASE("exact box: too heavy for the friction slips by translation", "[grasp_verdict]") {
  const mesh::Mesh box = test_box();
  // 2 mu F = 40 N; 4.5 kg weighs 44 N.
  const GraspVerdict v = judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.13), gripper(), 4.5);
  CHECK(v.closes);
  CHECK(v.reason == GraspReason::slips_translation);
  // Same box, more friction: holds.
  CHECK(judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.13), gripper(), 4.5, 0.8).holds);
  // A person pulling sideways adds to the load.
  GraspLoad pull;
  pull.external = Vec3(0, 45, 0);
  CHECK(judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.13), gripper(), 0.5, 0.5, 40, pull).reason ==
        GraspReason::slips_translation);
}

TEST_CASE("exact box: wide side, empty air, buried fingers, pose of the object", "[grasp_verdict]") {
  const mesh::Mesh box = test_box();
  CHECK(judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.13, Vec3(0, 1, 0)), gripper(), 0.5).reason ==
        GraspReason::too_wide);
  const GraspVerdict air = judge_grasp(box, Pose3::Identity(), top_grasp(0.3, 0, 0.13), gripper(), 0.5);
  CHECK(air.reason == GraspReason::no_contact);
  CHECK_FALSE(air.closes);
  // Palm pressed into the top face.
  CHECK(judge_grasp(box, Pose3::Identity(), top_grasp(0, 0, 0.10), gripper(), 0.5).reason == GraspReason::collision);
  // One finger starts inside the box (hand shifted along the closing axis).
  CHECK(judge_grasp(box, Pose3::Identity(), top_grasp(0.035, 0, 0.13), gripper(), 0.5).reason ==
        GraspReason::collision);
  // Fingers entirely buried: the whole hand inside a large box.
  const mesh::Mesh big = test::box_mesh({-0.3f, -0.3f, 0.0f}, {0.3f, 0.3f, 0.6f});
  HandPose deep = top_grasp(0.0, 0.0, 0.3, Vec3(1, 0, 0));
  const mesh::Mesh slab = test::box_mesh({-0.012f, -0.3f, 0.0f}, {0.012f, 0.3f, 0.6f});  // thin, fits between
  (void)big;
  CHECK(judge_grasp(slab, Pose3::Identity(), deep, gripper(), 0.5).reason == GraspReason::collision);
  // The object's pose matters, not its mesh frame: move and turn the box, move the hand with it.
  Pose3 obj = Pose3::Identity();
  obj.translate(Vec3(1.0, -2.0, 0.75));
  obj.rotate(Eigen::AngleAxisd(0.7, Vec3::UnitZ()));
  const Vec3 closing = obj.linear() * Vec3(1, 0, 0);
  const GraspVerdict moved = judge_grasp(box, obj, top_grasp(1.0, -2.0, 0.75 + 0.13, closing), gripper(), 0.5);
  CHECK(moved.holds);
  CHECK(moved.width == Approx(0.060).margin(1e-9));
}

TEST_CASE("exact box: pads half over an edge get half patches", "[grasp_verdict]") {
  const mesh::Mesh box = test_box();
  // Pad centres exactly on the vertical edges at y = +50 mm: half of each pad touches.
  const GraspVerdict v = judge_grasp(box, Pose3::Identity(), top_grasp(0, 0.05, 0.13), gripper(), 0.2);
  REQUIRE(v.closes);
  CHECK(v.pads[0].area == Approx(0.5 * gripper().pad_length * gripper().pad_width).epsilon(1e-6));
  CHECK(v.pads[1].centre.y() == Approx(0.005).margin(1e-6));  // hand y = -world y for this hand
}

// ---- the targets on the real scan ----------------------------------------------------
namespace {
constexpr const char* kCracker = "ycb/003_cracker_box/textured.obj";
constexpr double kCrackerMass = 0.411;  // YCB published mass (../shared/data/README.md)

struct Cracker {
  mesh::Mesh mesh;
  mesh::Aabb box;
  double cx = 0, cy = 0, top = 0;
};
Cracker load_cracker() {
  auto m = mesh::load_obj(test::data_path(kCracker));
  REQUIRE(m.ok());
  Cracker c;
  c.mesh = std::move(*m);
  c.box = mesh::bounds(c.mesh);
  c.cx = 0.5 * (c.box.lo.x() + c.box.hi.x());
  c.cy = 0.5 * (c.box.lo.y() + c.box.hi.y());
  c.top = c.box.hi.z();
  return c;
}
}  // namespace

TEST_CASE("cracker box: across the 72 mm side at the centre holds", "[grasp_verdict][ycb]") {
  MAGPIE_REQUIRE_DATA(kCracker);
  const Cracker c = load_cracker();
  const GraspVerdict v = judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx, c.cy, c.top - 0.02), gripper(), kCrackerMass);
  INFO("reason " << grasp_reason_name(v.reason) << " width " << v.width << " ratio " << v.load_ratio);
  CHECK(v.reason == GraspReason::holds);
  CHECK(v.width > 0.060);
  CHECK(v.width < 0.075);
  CHECK(v.load_ratio < 0.3);
  CHECK(v.pads[0].area > 1e-4);
  CHECK(v.pads[1].area > 1e-4);
}

TEST_CASE("cracker box: across the 164 mm side cannot close", "[grasp_verdict][ycb]") {
  MAGPIE_REQUIRE_DATA(kCracker);
  const Cracker c = load_cracker();
  const GraspVerdict v =
      judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx, c.cy, c.top - 0.02, Vec3(0, 1, 0)), gripper(), kCrackerMass);
  CHECK(v.reason == GraspReason::too_wide);
  CHECK_FALSE(v.closes);
}

TEST_CASE("cracker box: near the top edge far off the centre of mass slips", "[grasp_verdict][ycb]") {
  MAGPIE_REQUIRE_DATA(kCracker);
  const Cracker c = load_cracker();
  // 70 mm along the long side from the middle, pads reaching 5 mm past the top edge.
  const GraspVerdict v =
      judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx, c.cy + 0.07, c.top - 0.005), gripper(), kCrackerMass);
  INFO("ratio " << v.load_ratio << " torque " << v.axis_torque << " capacity " << v.torsion_capacity);
  CHECK(v.closes);
  CHECK(v.reason == GraspReason::slips_rotation);
  CHECK(v.torque_margin < 0);
  CHECK(v.axis_torque > 0.25);  // about 0.41 kg * 9.81 * 0.07 m (plus the scan's CoM offset)
}

TEST_CASE("cracker box: pads on a corner edge slip", "[grasp_verdict][ycb]") {
  MAGPIE_REQUIRE_DATA(kCracker);
  const Cracker c = load_cracker();
  // Pad centres on the two vertical corner edges at the end of the box: thin edge patches.
  const GraspVerdict v =
      judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx, c.box.hi.y(), c.top - 0.02), gripper(), kCrackerMass);
  INFO("areas " << v.pads[0].area << " " << v.pads[1].area << " ratio " << v.load_ratio);
  CHECK(v.closes);
  CHECK(v.reason == GraspReason::slips_rotation);
  CHECK(std::min(v.pads[0].area, v.pads[1].area) < 0.25 * gripper().pad_length * gripper().pad_width);
}

TEST_CASE("cracker box: fingers starting inside the object are a collision", "[grasp_verdict][ycb]") {
  MAGPIE_REQUIRE_DATA(kCracker);
  const Cracker c = load_cracker();
  // Shifted 40 mm along the closing axis: the -x finger starts inside the box.
  CHECK(judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx + 0.04, c.cy, c.top - 0.02), gripper(), kCrackerMass)
            .reason == GraspReason::collision);
  // Lowered 60 mm: the palm is inside the box.
  CHECK(judge_grasp(c.mesh, Pose3::Identity(), top_grasp(c.cx, c.cy, c.top - 0.06), gripper(), kCrackerMass).reason ==
        GraspReason::collision);
}
