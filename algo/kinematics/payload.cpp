#include "algo/kinematics/payload.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace magpie::kin {

void add_point_load(const LinkFrames& f, int link, const Vec3& p, double mass, JointVector& tau) {
  // Joint j (modified DH) turns about z of frame j+1 through its origin: the weight's moment
  // about that axis, (z x (p - o)) . (0, 0, -m g), is what the motor holds against.
  for (int j = 0; j < link && j < kArmJoints; ++j) {
    const Vec3 z = f[static_cast<std::size_t>(j + 1)].linear().col(2);
    const Vec3 r = p - f[static_cast<std::size_t>(j + 1)].translation();
    tau[static_cast<std::size_t>(j)] += mass * kGravity * (z.x() * r.y() - z.y() * r.x());
  }
}

JointVector arm_weight_torques(const ArmModel& arm, const LinkFrames& f) {
  JointVector tau{};
  for (int k = 1; k < kArmJoints; ++k) {
    const Vec3 mid = 0.5 * (f[static_cast<std::size_t>(k)].translation() + f[static_cast<std::size_t>(k + 1)].translation());
    add_point_load(f, k, mid, arm.link_mass[static_cast<std::size_t>(k - 1)], tau);
  }
  const Pose3& flange = f[kArmJoints];
  add_point_load(f, kArmJoints, flange.translation(), arm.link_mass[kArmJoints - 1], tau);
  add_point_load(f, kArmJoints, flange * Vec3(0, 0, arm.tool_com_z), arm.tool_mass, tau);
  return tau;
}

void ArmWeightFit::add(const ArmModel& nominal, const TorqueReading& r) {
  // Column i: the holding torques of part i alone at its nominal mass.
  const LinkFrames f = link_frames(nominal, r.q);
  Eigen::Matrix<double, kArmJoints, kParams> A = Eigen::Matrix<double, kArmJoints, kParams>::Zero();
  for (int i = 0; i < kParams; ++i) {
    ArmModel one = nominal;
    one.link_mass = {};
    one.tool_mass = 0;
    if (i < kArmJoints) one.link_mass[static_cast<std::size_t>(i)] = nominal.link_mass[static_cast<std::size_t>(i)];
    else one.tool_mass = nominal.tool_mass;
    const JointVector t = arm_weight_torques(one, f);
    for (int j = 0; j < kArmJoints; ++j) A(j, i) = t[static_cast<std::size_t>(j)];
  }
  Eigen::Matrix<double, kArmJoints, 1> y;
  for (int j = 0; j < kArmJoints; ++j) y(j) = r.tau[static_cast<std::size_t>(j)];
  if (!A.allFinite() || !y.allFinite()) return;
  ata_ += A.transpose() * A;
  atb_ += A.transpose() * y;
  ++n_;
}

ArmModel ArmWeightFit::calibrated(const ArmModel& nominal) const {
  if (n_ < kMinPostures) return nominal;
  // Ridge towards the nominal factors (1): 1e-3 of the mean diagonal.
  const double lambda = 1e-3 * ata_.trace() / kParams + 1e-12;
  const Eigen::Matrix<double, kParams, kParams> N =
      ata_ + lambda * Eigen::Matrix<double, kParams, kParams>::Identity();
  const Eigen::Matrix<double, kParams, 1> s =
      Eigen::LDLT<Eigen::Matrix<double, kParams, kParams>>(N).solve(atb_ + lambda * Eigen::Matrix<double, kParams, 1>::Ones());
  if (!s.allFinite()) return nominal;
  ArmModel out = nominal;
  for (int i = 0; i < kArmJoints; ++i) out.link_mass[static_cast<std::size_t>(i)] *= std::max(0.0, s(i));
  out.tool_mass *= std::max(0.0, s(kArmJoints));
  return out;
}

Result<PayloadEstimate> estimate_payload(const ArmModel& arm, const TorqueReading& before, const TorqueReading& after,
                                         double ref_z) {
  const LinkFrames f0 = link_frames(arm, before.q), f1 = link_frames(arm, after.q);
  const JointVector own0 = arm_weight_torques(arm, f0), own1 = arm_weight_torques(arm, f1);
  const Eigen::Matrix<double, 6, 6> J = jacobian(f1);
  const Vec3 pe = f1[kArmJoints].translation();
  const Vec3 r = f1[kArmJoints] * Vec3(0, 0, ref_z) - pe;  // reference point from the flange origin
  // Weight m g down at ref + d: tau = g [m (Jv_z + r_y Jw_x - r_x Jw_y) + (m d_y) Jw_x - (m d_x) Jw_y]
  // (Jv: the flange's linear rows, Jw: the angular rows), linear in (m, m d_x, m d_y).
  Eigen::Matrix<double, 6, 3> A;
  Eigen::Matrix<double, 6, 1> y;
  for (int j = 0; j < kArmJoints; ++j) {
    A(j, 0) = kGravity * (J(2, j) + r.y() * J(3, j) - r.x() * J(4, j));
    A(j, 1) = -kGravity * J(4, j);
    A(j, 2) = kGravity * J(3, j);
    const auto i = static_cast<std::size_t>(j);
    y(j) = (after.tau[i] - before.tau[i]) - (own1[i] - own0[i]);
  }
  if (!A.allFinite() || !y.allFinite()) return Error::make(Err::bad_argument, "payload: torques or posture not finite");
  const Eigen::Matrix3d N = A.transpose() * A;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(N);
  const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(2);
  // A posture whose joints cannot tell a weight from its offset (the load's lines all through
  // the same axes): the smallest direction is 1e-6 of the largest.
  if (!(hi > 0) || lo < 1e-6 * hi)
    return Error::make(Err::infeasible, "payload: the posture does not separate the mass from its offset (condition %.1e)",
                       hi > 0 ? lo / hi : 0.0);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(N);
  const Vec3 theta = ldlt.solve(A.transpose() * y);
  const Eigen::Matrix<double, 6, 1> res = y - A * theta;
  PayloadEstimate e;
  e.mass = theta(0);
  e.residual_rms = std::sqrt(res.squaredNorm() / 6.0);
  const double sigma2 = res.squaredNorm() / (6.0 - 3.0);
  const Eigen::Matrix3d cov = sigma2 * ldlt.solve(Eigen::Matrix3d::Identity());
  e.mass_sigma = std::sqrt(std::max(0.0, cov(0, 0)));
  if (std::abs(e.mass) > 1e-6) e.com_offset = Vec2(theta(1), theta(2)) / e.mass;
  return e;
}

}  // namespace magpie::kin
