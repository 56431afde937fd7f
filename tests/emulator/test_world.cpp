// The emulator's world wired into the board: object on the desk, gripper pads meeting the
// true mesh, lifting, slipping, dropping, handover, arm collisions, base collisions, odometry.
// Simulated time only (the board's clock steps the physics).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "algo/kinematics/forward.hpp"
#include "boards/emulator/emulator_board.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;
using namespace magpie::emu;

namespace {

EmulatorOptions options() {
  EmulatorOptions o;
  o.seed = 7;
  o.storage_root = test::temp_dir("world");
  return o;
}

void run_for(EmulatorBoard& b, double seconds) {
  const std::uint64_t step_us = 5000;  // the board's 200 Hz control rate
  const std::uint64_t end = b.sim_clock().now_us() + static_cast<std::uint64_t>(seconds * 1e6);
  while (b.sim_clock().now_us() < end) b.sim_clock().sleep_until_us(b.sim_clock().now_us() + step_us);
}

// Joints (q4 = q6 = 0) that point the hand straight down, found by a fine search on q5.
JointVector hand_down(double q2, double q3) {
  JointVector best{0, q2, q3, 0, 0, 0};
  double best_err = 1e9;
  for (double q5 = -1.6; q5 < 3.1; q5 += 0.0002) {
    JointVector q{0, q2, q3, 0, q5, 0};
    const double err = (kin::flange_pose(kEmulatorBoard.arm, q).linear().col(2) - Vec3(0, 0, -1)).norm();
    if (err < best_err) {
      best_err = err;
      best = q;
    }
  }
  return best;
}

// Moves the flange by dz (arm base frame, orientation kept) with small Jacobian steps.
JointVector raise(JointVector q, double dz) {
  for (int i = 0; i < 20; ++i) {
    Eigen::Matrix<double, 6, 1> twist = Eigen::Matrix<double, 6, 1>::Zero();
    twist(2) = dz / 20;
    const Eigen::Matrix<double, 6, 1> dq = kin::jacobian(kEmulatorBoard.arm, q).colPivHouseholderQr().solve(twist);
    for (int j = 0; j < kArmJoints; ++j) q[j] += dq(j);
  }
  return q;
}

// A scene whose desk and built-in box (60 x 100 x 150 mm) sit under the hand at joints q:
// pads across the 60 mm side, the hand centre 20 mm below the box top.
Scene scene_under_hand(const EmulatorBoard& b, const JointVector& q) {
  const Pose3 hand = b.world().hand_to_world(q, Pose2{});
  Scene s = default_scene();
  s.name = "under_hand";
  s.desk.box.center = Vec2(hand.translation().x(), hand.translation().y());
  s.desk.box.size = Vec2(0.3, 0.3);
  s.desk.box.height = hand.translation().z() + 0.02 - 0.15;
  const Vec3 closing = hand.linear().col(0);
  s.object.mesh = "builtin:box";
  s.object.x = s.object.y = 0;
  s.object.yaw = std::atan2(closing.y(), closing.x());
  s.person.position = Vec2(-2.0, -2.0);
  return s;
}

struct GraspRig {
  EmulatorBoard board{options()};
  JointVector q_grasp{}, q_lift{};
  void setup(Scene (*edit)(Scene) = nullptr) {
    q_grasp = hand_down(0.3, -1.0);
    q_lift = raise(q_grasp, 0.10);
    Scene s = scene_under_hand(board, q_grasp);
    if (edit) s = edit(s);
    REQUIRE(board.load_scene(s).ok());
    board.emu_arm().reset(q_grasp);
  }
  void close() {
    REQUIRE(board.gripper().command(0.0, 40.0).ok());
    run_for(board, 2.0);
  }
  void lift() {
    REQUIRE(board.arm().set_target(q_lift).ok());
    run_for(board, 3.0);
  }
};

}  // namespace

TEST_CASE("default scene: object rests on the desk by its lowest vertex, base at start", "[world]") {
  EmulatorBoard b(options());
  const World& w = b.world();
  REQUIRE(w.loaded());
  CHECK(w.object_state() == ObjectState::resting);
  const mesh::Aabb box = mesh::bounds(w.object_mesh(), w.object_pose());
  CHECK(box.lo.z() == Approx(w.desk_height()).margin(1e-5));
  CHECK(w.object_mesh().textured());
  CHECK(w.object_mass() == Approx(0.06 * 0.10 * 0.15 * 600).epsilon(1e-4));  // volume x 600 kg/m^3
  CHECK(b.emu_wheels().true_pose().x == 0.0);
  char d[200];
  b.describe(d, sizeof d);
  CHECK(std::strstr(d, "object=resting") != nullptr);
  CHECK(std::strstr(d, "faults=none") != nullptr);
}

TEST_CASE("camera pose is FK x base x arm mount x camera mount", "[world]") {
  EmulatorBoard b(options());
  const JointVector q = kEmulatorBoard.arm_home;
  const Pose2 base{1.0, 2.0, 0.5};
  const Pose3 cam = b.world().camera_to_world(q, base);
  Pose3 expect = Pose3::Identity();
  expect.translate(Vec3(1.0, 2.0, 0));
  expect.rotate(Eigen::AngleAxisd(0.5, Vec3::UnitZ()));
  expect.translate(Vec3(kEmulatorBoard.arm.mount_x, 0, kEmulatorBoard.arm.mount_height));
  expect = expect * kin::flange_pose(kEmulatorBoard.arm, q);
  expect.translate(Vec3(kEmulatorBoard.camera.mount_xyz[0], kEmulatorBoard.camera.mount_xyz[1], kEmulatorBoard.camera.mount_xyz[2]));
  CHECK(cam.matrix().isApprox(expect.matrix(), 1e-12));
  // The hand centre lies flange_to_tip - pad_length/2 ahead of the flange along the approach.
  const Pose3 hand = b.world().hand_to_world(q, base), flange = b.world().flange_to_world(q, base);
  CHECK((hand.translation() - flange.translation()).norm() ==
        Approx(kEmulatorBoard.gripper.flange_to_tip - 0.5 * kEmulatorBoard.gripper.pad_length));
}

TEST_CASE("gripper pads stop on the true box, the lifted box moves with the hand, opening drops it", "[world]") {
  GraspRig rig;
  rig.setup();
  World& w = rig.board.world();
  rig.close();
  const hal::GripperState gs = rig.board.gripper().state();
  CHECK(gs.width == Approx(0.060).margin(1e-4));
  CHECK(gs.contact[0]);
  CHECK(gs.contact[1]);
  CHECK(gs.force[0] == 40.0);
  CHECK(w.object_state() == ObjectState::gripped);
  CHECK_FALSE(rig.board.arm().state().collision);

  const double z0 = w.object_pose().translation().z();
  rig.lift();
  CHECK(w.object_state() == ObjectState::held);
  CHECK(w.last_verdict().holds);
  const Pose3 hand = w.hand_to_world(rig.board.arm().state().q, Pose2{});
  CHECK(w.object_pose().translation().z() - z0 == Approx(hand.translation().z() - (z0 + 0.13)).margin(0.005) );
  CHECK(w.object_pose().translation().z() > z0 + 0.08);

  REQUIRE(rig.board.gripper().command(0.085, 0.0).ok());
  run_for(rig.board, 2.0);
  CHECK(w.object_state() == ObjectState::resting);
  CHECK(mesh::bounds(w.object_mesh(), w.object_pose()).lo.z() == Approx(w.desk_height()).margin(1e-5));
}

TEST_CASE("too heavy a box slips out when lifted and falls back on the desk", "[world]") {
  GraspRig rig;
  rig.setup([](Scene s) {
    s.object.mass = 6.0;  // 59 N against 2 mu F = 40 N
    return s;
  });
  rig.close();
  CHECK(rig.board.world().object_state() == ObjectState::gripped);
  // The first judgement once it is off the desk: it slips. (The jaws stay closed on it as it
  // falls back, so it may be gripped and judged again, with the pads where it stopped.)
  REQUIRE(rig.board.arm().set_target(rig.q_lift).ok());
  bool held = false;
  for (int i = 0; i < 600 && rig.board.world().object_state() == ObjectState::gripped; ++i) {
    run_for(rig.board, 0.005);
    held = held || rig.board.world().object_state() == ObjectState::held;
  }
  CHECK_FALSE(held);
  CHECK(rig.board.world().last_verdict().reason == GraspReason::slips_translation);
  run_for(rig.board, 3.0);
  CHECK(rig.board.world().object_state() == ObjectState::resting);
  CHECK(mesh::bounds(rig.board.world().object_mesh(), rig.board.world().object_pose()).lo.z() ==
        Approx(rig.board.world().desk_height()).margin(1e-5));
}

TEST_CASE("grasp slip fault drops a held object after N seconds", "[world]") {
  GraspRig rig;
  rig.setup([](Scene s) {
    s.faults.grasp_slip_after_s = 2.5;
    return s;
  });
  char d[200];
  rig.board.describe(d, sizeof d);
  CHECK(std::strstr(d, "grasp_slip:2.5s") != nullptr);
  rig.close();            // 2 s gripped
  REQUIRE(rig.board.arm().set_target(rig.q_lift).ok());
  run_for(rig.board, 0.3);
  CHECK(rig.board.world().object_state() == ObjectState::held);
  run_for(rig.board, 2.0);  // past 2.5 s in the hand
  CHECK(rig.board.world().object_state() != ObjectState::held);
}

TEST_CASE("handover: the person takes the object when the gripper opens near them", "[world]") {
  GraspRig rig;
  rig.setup();
  rig.close();
  rig.lift();
  REQUIRE(rig.board.world().object_state() == ObjectState::held);
  // Put the person right at the held object (a scripted person who reached for it).
  Scene s = rig.board.world().scene();
  const Vec3 com = rig.board.world().object_com_world();
  (void)s;
  GraspRig rig2;
  rig2.setup([](Scene sc) { return sc; });
  Scene with_person = rig2.board.world().scene();
  with_person.person.position = Vec2(com.x() + 0.3, com.y());
  with_person.person.hand_height = com.z();
  REQUIRE(rig2.board.load_scene(with_person).ok());
  rig2.board.emu_arm().reset(rig2.q_grasp);
  rig2.close();
  rig2.lift();
  REQUIRE(rig2.board.world().object_state() == ObjectState::held);
  CHECK(rig2.board.world().last_verdict().tangential_load > rig2.board.world().object_mass() * 9.81);  // the pull
  REQUIRE(rig2.board.gripper().command(0.085, 0.0).ok());
  run_for(rig2.board, 1.0);
  CHECK(rig2.board.world().object_state() == ObjectState::with_person);
}

TEST_CASE("arm collision with the object and the desk is reported", "[world]") {
  GraspRig rig;
  rig.setup();
  CHECK_FALSE(rig.board.arm().state().collision);
  // Lower the open hand 60 mm: the palm meets the box top.
  REQUIRE(rig.board.arm().set_target(raise(rig.q_grasp, -0.06)).ok());
  run_for(rig.board, 2.0);
  CHECK(rig.board.arm().state().collision);
  CHECK(std::strcmp(rig.board.world().collision_what(), "none") != 0);
}

TEST_CASE("base odometry reproduces commanded motions within 2% of distance", "[world][wheels]") {
  struct Motion {
    double v, w, seconds;
  };
  const Motion motions[] = {{-0.4, 0.0, 4.0}, {0.3, 0.5, 6.0}, {0.0, 1.0, 3.0}, {-0.2, -0.3, 5.0}};
  for (const Motion& m : motions) {
    EmulatorBoard b(options());
    REQUIRE(b.wheels().set_velocity(m.v, m.w).ok());
    run_for(b, m.seconds);
    REQUIRE(b.wheels().set_velocity(0, 0).ok());
    run_for(b, 1.5);
    const hal::Odometry odo = b.wheels().odometry();
    const Pose2 truth = b.emu_wheels().true_pose();
    CHECK_FALSE(odo.bumper);
    const double travelled = std::max(odo.distance, 0.5 * b.wheels().model().track * std::abs(m.w) * m.seconds);
    const double err = std::hypot(odo.pose.x - truth.x, odo.pose.y - truth.y);
    INFO("motion v=" << m.v << " w=" << m.w << " error " << err << " m over " << travelled << " m");
    CHECK(travelled > 0.5);
    CHECK(err <= 0.02 * travelled);
  }
}

TEST_CASE("collisions always stop the base and raise the bumper", "[world][wheels]") {
  // Ahead: the desk (near edge 0.9 m, footprint radius 0.3 m).
  EmulatorBoard b(options());
  REQUIRE(b.wheels().set_velocity(0.4, 0.0).ok());
  run_for(b, 6.0);
  CHECK(b.wheels().odometry().bumper);
  CHECK(b.emu_wheels().true_pose().x < 0.6 + 1e-9);
  CHECK(b.emu_wheels().true_pose().x > 0.55);
  CHECK(b.wheels().odometry().v == 0.0);
  const double stopped_at = b.emu_wheels().true_pose().x;
  run_for(b, 2.0);
  CHECK(b.emu_wheels().true_pose().x == stopped_at);  // stays stopped, command cleared

  // Behind: the wall at x = -2.5 (10 cm thick).
  EmulatorBoard back(options());
  REQUIRE(back.wheels().set_velocity(-0.5, 0.0).ok());
  run_for(back, 10.0);
  CHECK(back.wheels().odometry().bumper);
  CHECK(back.emu_wheels().true_pose().x > -2.5 + 0.05 + 0.3 - 1e-9);

  // Every blocked footprint sampled over a grid is refused: no pose with the disc overlapping
  // the desk is ever reached while driving towards it from many headings.
  for (double heading = -0.6; heading <= 0.6; heading += 0.3) {
    EmulatorBoard h(options());
    h.emu_wheels().reset(Pose2{0, 0, heading});
    REQUIRE(h.wheels().set_velocity(0.5, 0.0).ok());
    run_for(h, 8.0);
    const Pose2 p = h.emu_wheels().true_pose();
    CHECK_FALSE(h.world().base_blocked(p.x, p.y));
    CHECK(h.wheels().odometry().bumper);
  }
}
