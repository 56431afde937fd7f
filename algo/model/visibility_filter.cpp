#include "algo/model/visibility_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::model {
namespace {

constexpr float kFar = std::numeric_limits<float>::infinity();

std::uint8_t bump(std::uint8_t c) { return c == 255 ? c : static_cast<std::uint8_t>(c + 1); }

}  // namespace

VisibilityFilter::VisibilityFilter(std::pmr::vector<pc::OrientedPoint>& pts, std::span<const BaCamera> views,
                                   const Intrinsics& K, int width, int height, const VisibilityParams& p,
                                   std::pmr::memory_resource* mr)
    : pts_(pts), views_(views), K_(K), p_(p), count_(mr), sum_(mr), d1_(mr), d2_(mr), cell_(mr), depth_(mr),
      tested_(mr), behind_(mr), front_(mr) {
  st_.points = static_cast<long>(pts.size());
  p_.cell_px = std::max(1, p_.cell_px);
  if (!p.enabled || pts.empty() || views.empty() || width <= 0 || height <= 0 || !(K.fx > 0) || !(K.fy > 0)) {
    phase_ = Phase::done;
    return;
  }
  if (p_.max_point_views > 0) {
    const std::size_t fit = std::max<std::size_t>(1, static_cast<std::size_t>(p_.max_point_views) / pts.size());
    view_step_ = (views.size() + fit - 1) / fit;
  }
  st_.views = static_cast<long>((views.size() + view_step_ - 1) / view_step_);
  gw_ = (width + p_.cell_px - 1) / p_.cell_px;
  gh_ = (height + p_.cell_px - 1) / p_.cell_px;
  cos_view_ = static_cast<float>(std::cos(deg2rad(p_.max_view_deg)));
  const std::size_t cells = static_cast<std::size_t>(gw_) * static_cast<std::size_t>(gh_);
  count_.resize(cells);
  sum_.resize(cells);
  d1_.resize(cells);
  d2_.resize(cells);
  cell_.resize(pts.size());
  depth_.resize(pts.size());
  tested_.assign(pts.size(), 0);
  behind_.assign(pts.size(), 0);
  front_.assign(pts.size(), 0);
  begin_view();
}

void VisibilityFilter::begin_view() {
  const BaCamera& c = views_[view_];
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R_[3 * r + k] = static_cast<float>(c.R(r, k));
    t_[r] = static_cast<float>(c.t(r));
  }
}

StepState VisibilityFilter::step(const Budget& budget) {
  return run_units(budget, st_.us, [&] { return phase_ == Phase::done; }, [&] { unit(); });
}

bool VisibilityFilter::bad(std::size_t i) const {
  const int b = behind_[i] + front_[i];
  return b >= p_.min_bad && b > p_.bad_share * tested_[i];
}

void VisibilityFilter::unit() {
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk));
  switch (phase_) {
    case Phase::clear: {
      const auto b = static_cast<std::ptrdiff_t>(next_);
      const auto e = static_cast<std::ptrdiff_t>(std::min(count_.size(), next_ + 4 * chunk));
      std::fill(count_.begin() + b, count_.begin() + e, 0.0f);
      std::fill(sum_.begin() + b, sum_.begin() + e, 0.0f);
      std::fill(d1_.begin() + b, d1_.begin() + e, kFar);
      std::fill(d2_.begin() + b, d2_.begin() + e, kFar);
      next_ = static_cast<std::size_t>(e);
      if (next_ < count_.size()) return;
      next_ = 0;
      phase_ = Phase::splat;
      return;
    }
    case Phase::splat: {
      // Every point facing the view covers the cells whose centres lie within splat_m of it
      // (its own at least) at its depth; the mean over a cell of a plane's splats is the
      // plane's depth there, as the discs lie evenly about it.
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      const float fx = static_cast<float>(K_.fx), fy = static_cast<float>(K_.fy);
      const float cx = static_cast<float>(K_.cx), cy = static_cast<float>(K_.cy);
      const float cell = static_cast<float>(p_.cell_px), splat = static_cast<float>(p_.splat_m);
      for (; next_ < e; ++next_) {
        cell_[next_] = -1;
        const pc::OrientedPoint& q = pts_[next_];
        const float X = R_[0] * q.x + R_[1] * q.y + R_[2] * q.z + t_[0];
        const float Y = R_[3] * q.x + R_[4] * q.y + R_[5] * q.z + t_[1];
        const float Z = R_[6] * q.x + R_[7] * q.y + R_[8] * q.z + t_[2];
        if (!(Z > 1e-3f)) continue;
        // The ray to the camera is -X: facing when -X . n > 0, tested when over cos_view |X|.
        const float nx = R_[0] * q.nx + R_[1] * q.ny + R_[2] * q.nz;
        const float ny = R_[3] * q.nx + R_[4] * q.ny + R_[5] * q.nz;
        const float nz = R_[6] * q.nx + R_[7] * q.ny + R_[8] * q.nz;
        const float f = -(X * nx + Y * ny + Z * nz);
        if (!(f > 0)) continue;
        const float iz = 1.0f / Z;
        const float u = (fx * X * iz + cx + 0.5f) / cell, v = (fy * Y * iz + cy + 0.5f) / cell;  // in cells
        const float r = fx * splat * iz / cell;
        const int c0 = static_cast<int>(std::floor(u)), r0 = static_cast<int>(std::floor(v));
        const int xa = std::max(0, static_cast<int>(std::floor(u - r))), xb = std::min(gw_ - 1, static_cast<int>(std::floor(u + r)));
        const int ya = std::max(0, static_cast<int>(std::floor(v - r))), yb = std::min(gh_ - 1, static_cast<int>(std::floor(v + r)));
        for (int gy = ya; gy <= yb; ++gy)
          for (int gx = xa; gx <= xb; ++gx) {
            const float du = gx + 0.5f - u, dv = gy + 0.5f - v;
            if (du * du + dv * dv > r * r && (gx != c0 || gy != r0)) continue;
            const std::size_t k = static_cast<std::size_t>(gy) * static_cast<std::size_t>(gw_) + static_cast<std::size_t>(gx);
            count_[k] += 1.0f;
            sum_[k] += Z;
            if (Z < d1_[k]) d2_[k] = d1_[k], d1_[k] = Z;
            else if (Z < d2_[k]) d2_[k] = Z;
          }
        if (c0 < 0 || r0 < 0 || c0 >= gw_ || r0 >= gh_) continue;
        const float nn = nx * nx + ny * ny + nz * nz, xx = X * X + Y * Y + Z * Z;
        if (f * f <= cos_view_ * cos_view_ * nn * xx) continue;
        cell_[next_] = r0 * gw_ + c0;
        depth_[next_] = Z;
      }
      if (next_ < pts_.size()) return;
      next_ = 0;
      phase_ = Phase::test;
      return;
    }
    case Phase::test: {
      const std::size_t e = std::min(pts_.size(), next_ + 4 * chunk);
      const float tol = static_cast<float>(p_.tol_m), hidden = static_cast<float>(p_.hidden_m);
      const float min_splats = static_cast<float>(p_.min_splats);
      for (; next_ < e; ++next_) {
        if (cell_[next_] < 0) continue;
        const auto k = static_cast<std::size_t>(cell_[next_]);
        const float z = depth_[next_];
        if (hidden > 0 && z > d2_[k] + hidden) continue;
        ++st_.tests;
        tested_[next_] = bump(tested_[next_]);
        if (count_[k] < min_splats) continue;
        const float off = z - sum_[k] / count_[k];
        if (off > tol) behind_[next_] = bump(behind_[next_]);
        else if (off < -tol) front_[next_] = bump(front_[next_]);
      }
      if (next_ < pts_.size()) return;
      next_ = 0;
      view_ += view_step_;
      if (view_ < views_.size()) {
        begin_view();
        phase_ = Phase::clear;
        return;
      }
      phase_ = Phase::compact;
      return;
    }
    case Phase::compact: {
      const std::size_t e = std::min(pts_.size(), next_ + 4 * chunk);
      for (; next_ < e; ++next_) {
        if (bad(next_)) {
          ++st_.dropped;
          st_.dropped_behind += behind_[next_] > front_[next_];
          continue;
        }
        if (write_ != next_) pts_[write_] = pts_[next_];
        ++write_;
      }
      if (next_ < pts_.size()) return;
      pts_.resize(write_);
      phase_ = Phase::done;
      return;
    }
    case Phase::done:
      return;
  }
}

}  // namespace magpie::model
