// Static joint torques of loads on the arm, and the mass of a held object from measured ones.
// Torques are holding torques: what the joint motors exert to keep the arm still (positive
// about each joint's axis), in N m. Gravity is -z of the arm base frame (an upright arm on a
// level base).
#pragma once
#include "algo/core/result.hpp"
#include "algo/kinematics/forward.hpp"

namespace magpie::kin {

inline constexpr double kGravity = 9.81;  // [m/s^2]

// The torques that hold `mass` [kg] at p (arm base frame) on link `link` (1..6: the joints
// 1..link carry it), added to tau.
void add_point_load(const LinkFrames& f, int link, const Vec3& p, double mass, JointVector& tau);

// The arm's own weight (ArmModel::link_mass, tool_mass) at the posture of f.
JointVector arm_weight_torques(const ArmModel& arm, const LinkFrames& f);

// One still posture of the arm and its measured torques.
struct TorqueReading {
  JointVector q{};
  JointVector tau{};
};

// The arm's own weight identified from still postures with nothing in the hand: each link's
// and the tool's mass as a factor on the nominal ones (ArmModel::link_mass, tool_mass), by
// least squares over the joints of every posture added, pulled weakly towards the nominal
// (link 1 turns about the vertical: its weight loads no joint and keeps its nominal mass).
// Fixed size: the normal equations only.
class ArmWeightFit {
 public:
  static constexpr int kParams = kArmJoints + 1;  // the six links and the tool
  static constexpr int kMinPostures = 10;
  void add(const ArmModel& nominal, const TorqueReading& r);
  int postures() const { return n_; }
  // The nominal model with the fitted masses (the nominal one below kMinPostures postures).
  ArmModel calibrated(const ArmModel& nominal) const;
  void reset() { *this = ArmWeightFit{}; }

 private:
  Eigen::Matrix<double, kParams, kParams> ata_ = Eigen::Matrix<double, kParams, kParams>::Zero();
  Eigen::Matrix<double, kParams, 1> atb_ = Eigen::Matrix<double, kParams, 1>::Zero();
  int n_ = 0;
};

struct PayloadEstimate {
  double mass = 0;                  // [kg]
  // The held object's centre of mass from the reference point, horizontally (arm base frame
  // x, y) [m]; its height is not observable from one posture under gravity alone.
  Vec2 com_offset = Vec2::Zero();
  double mass_sigma = 0;            // one standard error from the residual [kg]
  double residual_rms = 0;          // of the fit over the joints [N m]
};

// A load picked up between `before` (the object supported, the hand closed on it) and `after`
// (lifted, still): the torques' change, less the change the arm's own weight makes between
// the two postures (the nominal model; its error enters only through the posture change), is
// the weight of the load through the arm's Jacobian at `after`. Least squares over the joints
// for the mass and its horizontal offset from the reference point `ref_z` along the flange's
// z (the hand centre). Err::infeasible when the posture does not tell the three apart.
Result<PayloadEstimate> estimate_payload(const ArmModel& arm, const TorqueReading& before, const TorqueReading& after,
                                         double ref_z);

}  // namespace magpie::kin
