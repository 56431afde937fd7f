// F3's lower bound: an upper bound on the arm's manipulability w = sqrt(det(J J^T)) over every
// joint solution within the limits whose flange is at a position with its z axis (the hand's
// approach) along a direction. Tabulated once per arm, a board constant like manip_ref.
//
// w depends on joints 2..5 only: joint 1 turns the whole arm about the base z axis and joint 6
// turns the flange about its own z axis through its origin, and neither changes |det J|. So the
// pose is seen in the frame that turns with joint 1: the flange's (r, z) and the approach's
// components along (radial, tangential, up), a 2-D position grid times the cells of a 3-D grid
// over the direction cube [-1, 1]^3 that the unit sphere passes through (no pole where an angle
// parameter would degenerate). A grid over joints 2..5 is walked once; each sample raises its
// cell to its w; then every cell takes the max of its neighbours one cell each way in all five
// coordinates, which covers the configurations between the samples and the IK's tolerance
// (1 mm, 0.01 rad), and a margin goes on top. The bound is validated, not proved: tests check it
// against w at random joint configurations the grid never sampled and against the F3 of every
// verified candidate on the YCB models.
#pragma once
#include <cstdint>
#include <span>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"

namespace magpie::grasp {

struct ManipBoundParams {
  // Flange position in the arm base frame covered by the table (elsewhere: no bound). The
  // default spans where a desk-top object is reached (0.3-0.8 m out, -0.4..0.6 m up) and more.
  double r_lo = 0.10, r_hi = 1.00;
  double z_lo = -0.50, z_hi = 0.76;
  double cell = 0.03;  // [m] position cell
  int dir_cells = 12;  // direction cube cells per axis (2/12 = 0.17 per cell, about 10 degrees)
  // Joint grid steps [rad] for joints 2..5: joints 2 and 3 move the flange most per radian
  // (lever arms up to 0.75 and 0.5 m), so they are sampled finer.
  double q_step[4] = {0.04, 0.05, 0.08, 0.08};
  double margin = 1.05;  // multiplies the tabulated maximum
};

class ManipBound {
 public:
  // Bytes of storage build() needs for these parameters.
  static std::size_t bytes(const ManipBoundParams& p);
  // Fills the table into `storage` (at least bytes(p) bytes; the object refers to it
  // afterwards). Values are kept in 1/254 steps of w_ref (rounded up); 255 = at least w_ref.
  Status build(const ArmModel& arm, const ManipBoundParams& p, double w_ref, std::span<std::uint8_t> storage);
  // Upper bound on w for flange position `p` and approach (flange z axis) `a`, unit, in the arm
  // base frame; +infinity (no bound) outside the table or at least w_ref.
  double upper(const Vec3& p, const Vec3& a) const;
  bool ready() const { return !cells_.empty(); }

 private:
  int dir_cell(double v) const;
  std::size_t block(int ir, int iz) const { return (static_cast<std::size_t>(ir) * nz_ + iz) * nshell_; }
  ManipBoundParams p_;
  int nr_ = 0, nz_ = 0, nshell_ = 0;
  double w_ref_ = 0;
  std::span<std::int16_t> shell_;  // direction cube cell -> its index among the sphere's cells, or -1
  std::span<std::uint8_t> cells_;  // [r][z][shell cell]
};

}  // namespace magpie::grasp
