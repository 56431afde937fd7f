// Joint torque measurement through the HAL: the emulated arm reports the static holding
// torques of its own (as-built) weight with seeded sensor noise; the arm over the CiA 402
// drives has no torque in its PDO map and says so.
#include <catch2/catch.hpp>

#include <cmath>

#include "algo/kinematics/payload.hpp"
#include "tests/firmware/fixture.hpp"

using magpie::test::Booted;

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

TEST_CASE("arm torque: the arm over the CiA 402 drives reports no torque", "[torque]") {
  Booted b(1, "test-tmp/torque-can", true);
  std::string why;
  REQUIRE(b.boot(why));
  for (int i = 0; i < 200; ++i) b.fw.tick();
  CHECK_FALSE(b.board.arm().state().has_torque);
}
