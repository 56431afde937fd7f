// The emulated arm moves its joints together along the straight line in joint space, and the
// mission's capture plan, walked by that arm, never touches the desk or the object: the
// emulator's world (true desk, true mesh) judges every 5 ms step of every move.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "algo/capture/capture_plan.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/devices.hpp"
#include "boards/emulator/scene.hpp"
#include "boards/emulator/world.hpp"
#include "firmware/mission_work.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;
using namespace magpie::emu;

namespace {

constexpr double kDt = 0.005;  // the board's 200 Hz control rate

// Where the mission's near standoff puts the base for the default scene's box (x 1.05).
constexpr Pose2 kNearStandoff{0.5405, 0.0, 0.0};

}  // namespace

TEST_CASE("emulator arm: every joint moves along the straight line to its target and arrives together", "[arm]") {
  EmuArm arm(kEmulatorBoard.arm);
  const JointVector from = kEmulatorBoard.arm_home;
  arm.reset(from);
  JointVector to = from;
  const double delta[kArmJoints] = {0.9, -0.4, 0.7, 0.05, -1.2, 0.3};  // joints of very different travel
  for (int j = 0; j < kArmJoints; ++j) to[j] += delta[j];
  REQUIRE(arm.set_target(to).ok());
  int steps = 0, stopped_joints_while_moving = 0;
  double worst_off_line = 0;
  while ((steps == 0 || arm.state().moving) && steps < 20000) {
    arm.step(kDt);
    ++steps;
    const hal::ArmState st = arm.state();
    // The fraction of the way joint 0 has gone; every joint must have gone the same fraction.
    const double s = (st.q[0] - from[0]) / delta[0];
    int resting = 0;
    for (int j = 0; j < kArmJoints; ++j) {
      worst_off_line = std::max(worst_off_line, std::abs(st.q[j] - (from[j] + s * delta[j])));
      CHECK(std::abs(st.qd[j]) <= kEmulatorBoard.arm.joints[j].vmax + 1e-9);
      resting += std::abs(st.qd[j]) < 1e-9 ? 1 : 0;
    }
    if (st.moving && resting > 0 && s > 0.01 && s < 0.99) ++stopped_joints_while_moving;
  }
  INFO("steps " << steps << ", worst distance from the line " << worst_off_line << " rad");
  CHECK(worst_off_line < 1e-9);
  CHECK(stopped_joints_while_moving == 0);  // none arrives early and waits for the others
  for (int j = 0; j < kArmJoints; ++j) CHECK(arm.state().q[j] == Approx(to[j]).margin(1e-9));
  CHECK(steps > 10);
  CHECK(steps < 20000);
}

TEST_CASE("emulator arm: stop holds where it is, a frozen joint stays while the others go on", "[arm]") {
  EmuArm arm(kEmulatorBoard.arm);
  const JointVector from = kEmulatorBoard.arm_home;
  arm.reset(from);
  JointVector to = from;
  for (int j = 0; j < kArmJoints; ++j) to[j] += 0.5;
  REQUIRE(arm.set_target(to).ok());
  for (int i = 0; i < 40; ++i) arm.step(kDt);
  REQUIRE(arm.state().moving);
  arm.stop();
  const JointVector held = arm.state().q;
  for (int i = 0; i < 40; ++i) arm.step(kDt);
  CHECK_FALSE(arm.state().moving);
  for (int j = 0; j < kArmJoints; ++j) CHECK(arm.state().q[j] == held[j]);

  arm.set_frozen_joint(2);
  REQUIRE(arm.set_target(to).ok());
  for (int i = 0; i < 4000 && arm.state().q[0] != to[0]; ++i) arm.step(kDt);
  CHECK(arm.state().q[0] == Approx(to[0]));
  CHECK(arm.state().q[2] == held[2]);
  CHECK(arm.state().moving);  // joint 3 never gets there

  // Out of the limits: refused, the target unchanged.
  JointVector bad = to;
  bad[1] = kEmulatorBoard.arm.joints[1].hi + 0.1;
  CHECK(arm.set_target(bad).code() == Err::out_of_range);
  CHECK(arm.state().target[1] == to[1]);
}

TEST_CASE("capture plan: the arm walks the mission's near leg without touching the desk or the object", "[arm]") {
  // Default scene: the box on the desk; a ring dense enough for tracking (8 degrees apart) has
  // viewpoints whose IK swings the hand down through the desk between them.
  World world(kEmulatorBoard);
  REQUIRE(world.load(default_scene()).ok());
  const Vec3 object(1.05, 0, 0.525);
  const capture::CaptureParams cp = fw::mission_capture_params(kEmulatorBoard, 0);
  auto plan = capture::plan_capture(kEmulatorBoard.arm, kEmulatorBoard.camera, kNearStandoff, object,
                                    world.desk_height(), kEmulatorBoard.arm_home, cp);
  REQUIRE(plan.ok());
  INFO("views " << plan->count << ", unreachable " << plan->rejected_unreachable << ", near the desk "
                << plan->rejected_desk << ", the desk on the way " << plan->rejected_path);
  CHECK(plan->count >= 60);
  EmuArm arm(kEmulatorBoard.arm);
  arm.reset(kEmulatorBoard.arm_home);
  EmuGripper gripper(kEmulatorBoard.gripper);
  int collided_in_move = -1;
  for (int v = 0; v < plan->count && collided_in_move < 0; ++v) {
    REQUIRE(arm.set_target(plan->views[static_cast<std::size_t>(v)].q).ok());
    for (int i = 0; i < 4000 && (i == 0 || arm.state().moving); ++i) {
      arm.step(kDt);
      world.step(kDt, arm, gripper, kNearStandoff);
      if (world.arm_collision()) {
        collided_in_move = v;
        break;
      }
    }
  }
  INFO("collision (" << world.collision_what() << ") on the way to view " << collided_in_move);
  CHECK(collided_in_move == -1);
  CHECK(std::string(world.first_collision()) == "none");
}
