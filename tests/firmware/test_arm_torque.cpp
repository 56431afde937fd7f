// Joint torque measurement through the HAL: the emulated arm reports the static holding
// torques of its own (as-built) weight with seeded sensor noise; the arm over the CiA 402
// drives reports the same torques as its drives measure them (torque actual in TPDO3, per mille
// of the rated torque) while it stands still, and none while it moves or a drive's torque fails.
#include <catch2/catch.hpp>

#include <cmath>

#include "algo/kinematics/payload.hpp"
#include "tests/firmware/fixture.hpp"

using magpie::test::Booted;
using magpie::test::final_line;

TEST_CASE("arm torque: the emulated arm reads its own weight with seeded noise", "[torque]") {
  Booted a(3, "test-tmp/torque-a"), b(3, "test-tmp/torque-b"), c(4, "test-tmp/torque-c");
  std::string why;
  REQUIRE(a.boot(why));
  REQUIRE(b.boot(why));
  REQUIRE(c.boot(why));
  for (int i = 0; i < 50; ++i) a.fw.tick(), b.fw.tick(), c.fw.tick();
  const magpie::hal::ArmState s = a.board.arm().state();
  REQUIRE(s.has_torque);
  const auto& built = a.board.world().built_arm();
  const magpie::JointVector expect = magpie::kin::arm_weight_torques(built, magpie::kin::link_frames(built, s.q));
  double worst = 0, largest = 0;
  for (int j = 0; j < magpie::kArmJoints; ++j) {
    worst = std::max(worst, std::abs(s.tau[j] - expect[j]));
    largest = std::max(largest, std::abs(expect[j]));
  }
  INFO("largest holding torque " << largest << " N m, worst reading off it " << worst << " N m");
  CHECK(largest > 1.0);                                    // the arm's weight loads its joints
  CHECK(worst < 5 * magpie::emu::EmuArm::kTorqueNoiseNm);  // within the noise
  CHECK(worst > 0);                                        // and the noise is there
  // Same seed, same readings; another seed, other noise.
  CHECK(b.board.arm().state().tau == s.tau);
  CHECK(c.board.arm().state().tau != s.tau);
}

TEST_CASE("arm torque: the arm over the CiA 402 drives reports its drives' torque actual while it stands still", "[torque]") {
  Booted b(1, "test-tmp/torque-can", true);
  std::string why;
  REQUIRE(b.boot(why));
  for (int i = 0; i < 200; ++i) b.fw.tick();
  const magpie::hal::ArmState s = b.board.arm().state();
  REQUIRE(s.has_torque);
  const auto& built = b.board.world().built_arm();
  const magpie::JointVector expect = magpie::kin::arm_weight_torques(built, magpie::kin::link_frames(built, s.q));
  double worst = 0;
  for (int j = 0; j < magpie::kArmJoints; ++j) {
    const double step = magpie::emu::EmuCanDrives::kRatedTorqueMnm[j] * 1e-6;  // 1 per mille of rated [N m]
    worst = std::max(worst, std::abs(s.tau[j] - expect[j]));
    // A whole number of the drive's steps.
    CHECK(std::abs(s.tau[j] / step - std::round(s.tau[j] / step)) < 1e-6);
  }
  INFO("worst reading off the as-built arm's torque " << worst << " N m");
  CHECK(worst < 5 * magpie::emu::EmuArm::kTorqueNoiseNm + 0.025);  // noise and half a 0.05 N m step
  // Moving: no torque (its TPDO3s are made invalid); still again: torque again.
  magpie::JointVector q = s.q;
  q[1] += 0.3;
  REQUIRE(b.board.arm().set_target(q).ok());
  bool without = false;
  for (int i = 0; i < 20; ++i) {
    b.fw.tick();
    without = without || !b.board.arm().state().has_torque;
  }
  CHECK(without);
  CHECK(b.board.arm().state().moving);
  for (int i = 0; i < 400; ++i) b.fw.tick();
  REQUIRE_FALSE(b.board.arm().state().moving);
  CHECK(b.board.arm().state().has_torque);
  // A drive whose torque actual reads beyond its max torque: no torque, said by name, no stop.
  b.port.take_output();
  REQUIRE(final_line(b.send("fault inject torque_fault 2")).rfind("ok", 0) == 0);
  const std::string out = b.send("wait 0.1");
  INFO(out);
  CHECK_FALSE(b.board.arm().state().has_torque);
  CHECK(out.find("# event drive node 2 (joint2) torque actual 32767 per mille is beyond its max torque 3000: reading "
                 "dropped (no joint torque)") != std::string::npos);
  CHECK(final_line(b.send("status")).find("state=ready") != std::string::npos);
  const std::string drives = b.send("drives");
  CHECK(drives.find("drive 2 torque_error=drive node 2 (joint2) torque actual 32767") != std::string::npos);
  REQUIRE(final_line(b.send("fault clear")).rfind("ok", 0) == 0);
  b.send("wait 0.05");
  CHECK(b.board.arm().state().has_torque);
  // A silent drive: no torque within three SYNC cycles.
  REQUIRE(final_line(b.send("fault inject can_silent 4")).rfind("ok", 0) == 0);
  for (int i = 0; i < 6; ++i) b.fw.tick();
  CHECK_FALSE(b.board.arm().state().has_torque);
}
