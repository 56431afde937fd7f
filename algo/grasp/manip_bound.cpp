#include "algo/grasp/manip_bound.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <Eigen/QR>

#include "algo/kinematics/forward.hpp"

namespace magpie::grasp {
namespace {

int cells_over(double lo, double hi, double cell) { return static_cast<int>(std::ceil((hi - lo) / cell - 1e-9)); }

// Does the unit sphere pass through direction cube cell (a, b, c) of n per axis?
bool on_sphere(int a, int b, int c, int n) {
  double near2 = 0, far2 = 0;
  for (int i : {a, b, c}) {
    const double lo = -1 + 2.0 * i / n, hi = -1 + 2.0 * (i + 1) / n;
    const double near = lo > 0 ? lo : (hi < 0 ? -hi : 0);
    near2 += near * near;
    far2 += std::max(lo * lo, hi * hi);
  }
  return near2 <= 1 + 1e-9 && far2 >= 1 - 1e-9;
}

int shell_count(int n) {
  int k = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < n; ++c) k += on_sphere(a, b, c, n);
  return k;
}

// Joint grid: evenly spaced over the limits, or over one turn (periodic) when the limits
// allow a full turn or more (w and the flange pose repeat every 2 pi).
int grid(const DhJoint& j, double step, double* out, int cap) {
  if (j.hi - j.lo >= 2 * kPi) {
    const int n = std::min(cap, static_cast<int>(std::ceil(2 * kPi / step)));
    for (int k = 0; k < n; ++k) out[k] = -kPi + 2 * kPi * k / n;
    return n;
  }
  const int n = std::min(cap, static_cast<int>(std::ceil((j.hi - j.lo) / step)) + 1);
  for (int k = 0; k < n; ++k) out[k] = j.lo + (j.hi - j.lo) * k / (n - 1);
  return n;
}

}  // namespace

std::size_t ManipBound::bytes(const ManipBoundParams& p) {
  const int nd = p.dir_cells;
  const std::size_t map = static_cast<std::size_t>(nd) * nd * nd * sizeof(std::int16_t);
  return map + static_cast<std::size_t>(cells_over(p.r_lo, p.r_hi, p.cell)) * cells_over(p.z_lo, p.z_hi, p.cell) *
                   shell_count(nd);
}

int ManipBound::dir_cell(double v) const {
  const int nd = p_.dir_cells;
  return std::clamp(static_cast<int>(std::floor((v + 1) * 0.5 * nd)), 0, nd - 1);
}

Status ManipBound::build(const ArmModel& arm, const ManipBoundParams& p, double w_ref,
                         std::span<std::uint8_t> storage) {
  if (!(w_ref > 0)) return Error::make(Err::config, "manipulability bound: w_ref must be > 0");
  if (p.dir_cells < 2 || p.dir_cells > 32 || !(p.cell > 0) || !(p.r_hi > p.r_lo) || !(p.z_hi > p.z_lo))
    return Error::make(Err::out_of_range, "manipulability bound: bad table shape");
  for (double s : p.q_step)
    if (!(s > 1e-3)) return Error::make(Err::out_of_range, "manipulability bound: joint step %g too small", s);
  if (storage.size() < bytes(p))
    return Error::make(Err::pool_exhausted, "manipulability bound: %zu bytes needed, %zu given", bytes(p),
                       storage.size());
  p_ = p;
  w_ref_ = w_ref;
  const int nd = p.dir_cells, ncube = nd * nd * nd;
  nr_ = cells_over(p.r_lo, p.r_hi, p.cell);
  nz_ = cells_over(p.z_lo, p.z_hi, p.cell);
  shell_ = {reinterpret_cast<std::int16_t*>(storage.data()), static_cast<std::size_t>(ncube)};
  nshell_ = 0;
  for (int a = 0; a < nd; ++a)
    for (int b = 0; b < nd; ++b)
      for (int c = 0; c < nd; ++c)
        shell_[(a * nd + b) * nd + c] = on_sphere(a, b, c, nd) ? static_cast<std::int16_t>(nshell_++) : -1;
  cells_ = storage.subspan(ncube * sizeof(std::int16_t), static_cast<std::size_t>(nr_) * nz_ * nshell_);
  std::memset(cells_.data(), 0, cells_.size());

  // Joints 2..5 on their grids; joint 1 at 0 and joint 6 at 0 (neither changes w).
  constexpr int kCap = 512;
  double qs[4][kCap];
  int nq[4];
  for (int j = 0; j < 4; ++j) nq[j] = grid(arm.joints[j + 1], p.q_step[j], qs[j], kCap);
  Pose3 d[3][kCap];  // DH transforms of joints 2..4 per grid value
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k < nq[j]; ++k) d[j][k] = kin::dh_transform(arm.joints[j + 1], qs[j][k]);
  // Joint 5 only turns what follows it: per grid value, the flange's z axis and its offset
  // from frame 5's origin (which joint 5 does not move), both in frame 4.
  const Pose3 d6 = kin::dh_transform(arm.joints[5], 0.0);
  Vec3 z6_in4[kCap], off_in4[kCap];
  for (int k = 0; k < nq[3]; ++k) {
    const Pose3 d5 = kin::dh_transform(arm.joints[4], qs[3][k]);
    z6_in4[k] = d5.linear() * d6.linear().col(2);
    off_in4[k] = d5.linear() * d6.translation();
  }
  const Pose3 t1 = kin::dh_transform(arm.joints[0], 0.0);
  const Pose3 d5_0 = kin::dh_transform(arm.joints[4], 0.0);
  const double to_units = p.margin / w_ref * 254.0;
  const double inv_cell = 1.0 / p.cell;
  for (int i2 = 0; i2 < nq[0]; ++i2) {
    const Pose3 t2 = t1 * d[0][i2];
    for (int i3 = 0; i3 < nq[1]; ++i3) {
      const Pose3 t3 = t2 * d[1][i3];
      for (int i4 = 0; i4 < nq[2]; ++i4) {
        const Pose3 t4 = t3 * d[2][i4];
        const Pose3 t5 = t4 * d5_0;
        // |det J| does not depend on the reference point: take frame 5's origin, which joint
        // 5 leaves in place, so joints 1..5's columns are fixed here and det J is linear in
        // joint 6's column: |prod R_ii| * |n . col6|, n the unit normal of the first five.
        const Vec3 p5 = t5.translation(), z5 = t5.linear().col(2);
        Eigen::Matrix<double, 6, 5> m;
        const Pose3* fr[4] = {&t1, &t2, &t3, &t4};
        for (int i = 0; i < 4; ++i) {
          const Vec3 z = fr[i]->linear().col(2);
          m.block<3, 1>(0, i) = z.cross(p5 - fr[i]->translation());
          m.block<3, 1>(3, i) = z;
        }
        m.block<3, 1>(0, 4).setZero();
        m.block<3, 1>(3, 4) = z5;
        const Eigen::HouseholderQR<Eigen::Matrix<double, 6, 5>> qr(m);
        double vol = 1;
        for (int i = 0; i < 5; ++i) vol *= qr.matrixQR()(i, i);
        Eigen::Matrix<double, 6, 1> n = Eigen::Matrix<double, 6, 1>::Zero();
        n(5) = 1;
        n = qr.householderQ() * n;
        const double scale = std::abs(vol) * to_units;
        const Mat3 r4 = t4.linear();
        for (int i5 = 0; i5 < nq[3]; ++i5) {
          const Vec3 z6 = r4 * z6_in4[i5], off = r4 * off_in4[i5];
          const Vec3 p6 = p5 + off;
          // Joint 6's column about p5: z6 x (p5 - p6) = off x z6.
          const Vec3 lin = off.cross(z6);
          const double w_units = scale * std::abs(n.head<3>().dot(lin) + n.tail<3>().dot(z6));
          const double r = std::hypot(p6.x(), p6.y());
          const int ir = static_cast<int>(std::floor((r - p.r_lo) * inv_cell));
          const int iz = static_cast<int>(std::floor((p6.z() - p.z_lo) * inv_cell));
          if (ir < 0 || ir >= nr_ || iz < 0 || iz >= nz_ || r < 1e-9) continue;
          const double c = p6.x() / r, s = p6.y() / r;
          const int ia = dir_cell(z6.x() * c + z6.y() * s), ib = dir_cell(-z6.x() * s + z6.y() * c),
                    ic = dir_cell(z6.z());
          const int sh = shell_[(ia * nd + ib) * nd + ic];
          if (sh < 0) continue;  // rounding at a cell corner: the dilation below covers it
          const std::uint8_t v = static_cast<std::uint8_t>(std::min(255.0, std::ceil(w_units)));
          std::uint8_t& cell = cells_[block(ir, iz) + sh];
          cell = std::max(cell, v);
        }
      }
    }
  }

  // Dilation. Directions first, per position block: each sphere cell takes the max over its
  // 3x3x3 neighbourhood (cells off the sphere hold nothing).
  std::uint8_t tmp[32 * 32 * 32];
  const std::size_t nshell = static_cast<std::size_t>(nshell_);
  for (int ir = 0; ir < nr_; ++ir)
    for (int iz = 0; iz < nz_; ++iz) {
      std::uint8_t* blk = cells_.data() + block(ir, iz);
      std::memcpy(tmp, blk, nshell);
      for (int a = 0; a < nd; ++a)
        for (int b = 0; b < nd; ++b)
          for (int c = 0; c < nd; ++c) {
            const int self = shell_[(a * nd + b) * nd + c];
            if (self < 0) continue;
            std::uint8_t mx = 0;
            for (int da = -1; da <= 1; ++da)
              for (int db = -1; db <= 1; ++db)
                for (int dc = -1; dc <= 1; ++dc) {
                  const int x = a + da, y = b + db, z = c + dc;
                  if (x < 0 || y < 0 || z < 0 || x >= nd || y >= nd || z >= nd) continue;
                  const int k = shell_[(x * nd + y) * nd + z];
                  if (k >= 0) mx = std::max(mx, tmp[k]);
                }
            blk[self] = mx;
          }
    }
  // Then r and z, one axis at a time (a 3-wide max along the axis, the previous block kept).
  std::uint8_t prev[32 * 32 * 32], cur[32 * 32 * 32];
  auto dilate_line = [&](int n, auto block_at) {
    std::memset(prev, 0, nshell);
    for (int i = 0; i < n; ++i) {
      std::uint8_t* here = cells_.data() + block_at(i);
      std::memcpy(cur, here, nshell);
      const std::uint8_t* next = i + 1 < n ? cells_.data() + block_at(i + 1) : nullptr;
      for (std::size_t k = 0; k < nshell; ++k) {
        std::uint8_t mx = std::max(prev[k], cur[k]);
        if (next) mx = std::max(mx, next[k]);
        here[k] = mx;
      }
      std::memcpy(prev, cur, nshell);
    }
  };
  for (int iz = 0; iz < nz_; ++iz) dilate_line(nr_, [&](int i) { return block(i, iz); });
  for (int ir = 0; ir < nr_; ++ir) dilate_line(nz_, [&](int i) { return block(ir, i); });
  return ok_status();
}

double ManipBound::upper(const Vec3& p, const Vec3& a) const {
  constexpr double kNone = std::numeric_limits<double>::infinity();
  if (cells_.empty()) return kNone;
  const double r = std::hypot(p.x(), p.y());
  const int ir = static_cast<int>(std::floor((r - p_.r_lo) / p_.cell));
  const int iz = static_cast<int>(std::floor((p.z() - p_.z_lo) / p_.cell));
  if (ir < 0 || ir >= nr_ || iz < 0 || iz >= nz_ || r < 1e-9) return kNone;
  const double c = p.x() / r, s = p.y() / r;
  const int nd = p_.dir_cells;
  const int ia = dir_cell(a.x() * c + a.y() * s), ib = dir_cell(-a.x() * s + a.y() * c), ic = dir_cell(a.z());
  const int sh = shell_[(ia * nd + ib) * nd + ic];
  if (sh < 0) return kNone;
  const std::uint8_t v = cells_[block(ir, iz) + sh];
  return v >= 255 ? kNone : v / 254.0 * w_ref_;
}

}  // namespace magpie::grasp
