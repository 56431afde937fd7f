// The held object's mass from joint torques (algo/kinematics/payload.hpp): torques generated
// from known loads on a point-mass arm a few per cent off its nominal description, with the
// emulated sensors' noise, averaged as the mission averages them.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "algo/kinematics/payload.hpp"
#include "boards/emulator/board_desc.hpp"

using namespace magpie;

namespace {

constexpr double kNoiseNm = 0.05;  // the emulated joints' torque noise (EmuArm::kTorqueNoiseNm)
constexpr int kReadings = 20;      // the mission averages 20 readings per posture

ArmModel built_off_nominal() {
  ArmModel a = emu::kEmulatorBoard.arm;
  const double f[kArmJoints] = {1.04, 0.97, 1.03, 0.96, 1.05, 0.98};
  for (int i = 0; i < kArmJoints; ++i) a.link_mass[static_cast<std::size_t>(i)] *= f[i];
  a.tool_mass *= 1.03;
  return a;
}

// What the sensors read, averaged: the built arm's weight plus a load of `mass` at `com`
// (arm base frame), plus noise.
JointVector read(const ArmModel& built, const JointVector& q, double mass, const Vec3& com, std::mt19937_64& rng) {
  const kin::LinkFrames f = kin::link_frames(built, q);
  JointVector tau = kin::arm_weight_torques(built, f);
  if (mass > 0) kin::add_point_load(f, kArmJoints, com, mass, tau);
  std::normal_distribution<double> noise(0.0, kNoiseNm);
  JointVector avg{};
  for (int k = 0; k < kReadings; ++k)
    for (int j = 0; j < kArmJoints; ++j) avg[static_cast<std::size_t>(j)] += tau[static_cast<std::size_t>(j)] + noise(rng);
  for (double& v : avg) v /= kReadings;
  return avg;
}

// A grasp posture over a desk ahead of the arm and the one 3 cm above it (a short lift:
// shoulder and elbow open a little, the wrist keeps the hand's orientation roughly).
constexpr JointVector kGrasp{0.05, 0.45, -1.35, 0.02, 0.95, -0.03};
constexpr JointVector kLifted{0.05, 0.40, -1.38, 0.02, 1.02, -0.03};

double ref_z() { return emu::kEmulatorBoard.gripper.flange_to_tip - 0.5 * emu::kEmulatorBoard.gripper.pad_length; }

// The arm's own weight fitted from still postures with the hand empty, as the mission fits it
// during the capture: one noisy reading per posture.
ArmModel fitted(const ArmModel& nominal, const ArmModel& built, std::mt19937_64& rng, int postures) {
  kin::ArmWeightFit fit;
  std::uniform_real_distribution<double> j1(-0.6, 0.6), j2(-0.4, 0.7), j3(-1.8, -0.6), j4(-0.8, 0.8), j5(0.3, 1.8),
      j6(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, kNoiseNm);
  for (int k = 0; k < postures; ++k) {
    const JointVector q{j1(rng), j2(rng), j3(rng), j4(rng), j5(rng), j6(rng)};
    JointVector tau = kin::arm_weight_torques(built, kin::link_frames(built, q));
    for (double& t : tau) t += noise(rng);
    fit.add(nominal, kin::TorqueReading{q, tau});
  }
  REQUIRE(fit.postures() == postures);
  return fit.calibrated(nominal);
}

}  // namespace

TEST_CASE("payload: the arm's own weight is fitted from still postures", "[payload]") {
  const ArmModel nominal = emu::kEmulatorBoard.arm;
  const ArmModel built = built_off_nominal();
  std::mt19937_64 rng(3);
  const ArmModel cal = fitted(nominal, built, rng, 120);
  // Judged by what it predicts at postures it was not fitted on (links whose weights load the
  // joints alike share their mass between them: the torques are what must come out right).
  std::uniform_real_distribution<double> d(-0.5, 0.5);
  double err_nominal = 0, err_fit = 0;
  constexpr int kPostures = 50;
  for (int k = 0; k < kPostures; ++k) {
    const JointVector q{d(rng), 0.2 + d(rng), -1.2 + d(rng), d(rng), 1.0 + d(rng), d(rng)};
    const JointVector t = kin::arm_weight_torques(built, kin::link_frames(built, q));
    const JointVector n = kin::arm_weight_torques(nominal, kin::link_frames(nominal, q));
    const JointVector c = kin::arm_weight_torques(cal, kin::link_frames(cal, q));
    for (int j = 0; j < kArmJoints; ++j) {
      err_nominal += std::pow(n[static_cast<std::size_t>(j)] - t[static_cast<std::size_t>(j)], 2) / (kPostures * kArmJoints);
      err_fit += std::pow(c[static_cast<std::size_t>(j)] - t[static_cast<std::size_t>(j)], 2) / (kPostures * kArmJoints);
    }
  }
  INFO("rms torque error of the arm's own weight: nominal " << std::sqrt(err_nominal) << " N m, fitted "
                                                            << std::sqrt(err_fit) << " N m");
  CHECK(std::sqrt(err_fit) < 0.01);
  CHECK(std::sqrt(err_fit) < 0.2 * std::sqrt(err_nominal));
  // Below the fit's minimum the nominal model is kept.
  kin::ArmWeightFit few;
  few.add(nominal, kin::TorqueReading{kGrasp, kin::arm_weight_torques(built, kin::link_frames(built, kGrasp))});
  CHECK(few.calibrated(nominal).link_mass == nominal.link_mass);
}

TEST_CASE("payload: the mass and offset of known loads come back from noisy torques", "[payload]") {
  const ArmModel nominal = emu::kEmulatorBoard.arm;
  const ArmModel built = built_off_nominal();
  std::mt19937_64 rng(7);
  const ArmModel cal = fitted(nominal, built, rng, 120);
  const kin::LinkFrames f1 = kin::link_frames(nominal, kLifted);
  const Vec3 hand = f1[kArmJoints] * Vec3(0, 0, ref_z());
  struct Load {
    double kg;
    Vec3 offset;  // centre of mass from the hand centre [m]
  };
  for (const Load& l : {Load{0.066, Vec3(0.0, 0.0, 0.0)}, Load{0.411, Vec3(0.02, -0.01, -0.03)},
                        Load{0.603, Vec3(-0.01, 0.03, 0.05)}, Load{0.895, Vec3(0.04, 0.02, 0.0)}}) {
    kin::TorqueReading before{kGrasp, read(built, kGrasp, 0.0, Vec3::Zero(), rng)};
    kin::TorqueReading after{kLifted, read(built, kLifted, l.kg, hand + l.offset, rng)};
    auto e = kin::estimate_payload(cal, before, after, ref_z());
    REQUIRE(e.ok());
    INFO("load " << l.kg << " kg: estimated " << e->mass << " kg sigma " << e->mass_sigma << " offset "
                 << e->com_offset.transpose() * 1000 << " mm residual " << e->residual_rms << " N m");
    // Within its own standard error (four of them), and the heavier loads within 3 %.
    CHECK(std::abs(e->mass - l.kg) < 4 * e->mass_sigma + 0.002);
    if (l.kg > 0.3) CHECK(std::abs(e->mass - l.kg) < 0.03 * l.kg);
    // The horizontal offset of the heavier loads within 15 mm (its height is not observable;
    // the wrist joints, near the load, see the offset with little leverage).
    if (l.kg > 0.3) CHECK((e->com_offset - l.offset.head<2>()).norm() < 0.015);
  }
}

TEST_CASE("payload: an empty hand weighs nothing once the arm's own weight is fitted", "[payload]") {
  // Short lifts (shoulder, elbow and wrist a few hundredths of a radian apart) from postures
  // all over the workspace, read without noise: what is left is the own-weight model's error.
  const ArmModel nominal = emu::kEmulatorBoard.arm;
  const ArmModel built = built_off_nominal();
  std::mt19937_64 rng(11);
  const ArmModel cal = fitted(nominal, built, rng, 120);
  std::uniform_real_distribution<double> d(-0.5, 0.5), lift(-0.08, 0.08);
  double worst_nominal = 0, worst_fit = 0;
  for (int k = 0; k < 30; ++k) {
    const JointVector q0{d(rng), 0.3 + d(rng), -1.2 + d(rng), d(rng), 1.0 + d(rng), d(rng)};
    JointVector q1 = q0;
    q1[1] += lift(rng), q1[2] += lift(rng), q1[4] += lift(rng);
    const kin::TorqueReading before{q0, kin::arm_weight_torques(built, kin::link_frames(built, q0))};
    const kin::TorqueReading after{q1, kin::arm_weight_torques(built, kin::link_frames(built, q1))};
    auto n = kin::estimate_payload(nominal, before, after, ref_z());
    auto c = kin::estimate_payload(cal, before, after, ref_z());
    if (!n.ok() || !c.ok()) continue;  // a posture that cannot separate mass and offset
    worst_nominal = std::max(worst_nominal, std::abs(n->mass));
    worst_fit = std::max(worst_fit, std::abs(c->mass));
  }
  INFO("empty hand weighed at most " << worst_nominal * 1000 << " g with the nominal arm, " << worst_fit * 1000
                                     << " g with the fitted one");
  CHECK(worst_fit < 0.003);
  CHECK(worst_fit < 0.5 * worst_nominal);
}

TEST_CASE("payload: torques that are not numbers are refused", "[payload]") {
  const ArmModel nominal = emu::kEmulatorBoard.arm;
  kin::TorqueReading before{kGrasp, kin::arm_weight_torques(nominal, kin::link_frames(nominal, kGrasp))};
  kin::TorqueReading after{kLifted, kin::arm_weight_torques(nominal, kin::link_frames(nominal, kLifted))};
  after.tau[2] = std::nan("");
  auto e = kin::estimate_payload(nominal, before, after, ref_z());
  REQUIRE_FALSE(e.ok());
  CHECK(e.error().code == Err::bad_argument);
}
