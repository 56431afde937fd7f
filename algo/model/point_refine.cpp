#include "algo/model/point_refine.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace magpie::model {
namespace {

constexpr std::uint64_t kMask = 0x1fffff;  // 21 bits per axis: 8 km of 4 mm cells

std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  return ((static_cast<std::uint64_t>(x) & kMask) << 42) | ((static_cast<std::uint64_t>(y) & kMask) << 21) |
         (static_cast<std::uint64_t>(z) & kMask);
}

Vec3 pos(const pc::OrientedPoint& q) { return Vec3(q.x, q.y, q.z); }

}  // namespace

PointRefiner::PointRefiner(std::pmr::vector<pc::OrientedPoint>& pts, const PointRefineParams& p,
                           std::pmr::memory_resource* mr)
    : pts_(pts), p_(p), cells_(mr), merged_(mr), drop_(mr), mr_(mr) {
  st_.points = static_cast<long>(pts.size());
  if (!p.enabled || pts.empty() || p.radius <= 0) {
    phase_ = Phase::done;
    return;
  }
  cells_.resize(pts.size());
  drop_.assign(pts.size(), 0);
}

std::uint64_t PointRefiner::key_of(const Vec3& x) const {
  return pack(static_cast<std::int64_t>(std::floor(x.x() / p_.radius)), static_cast<std::int64_t>(std::floor(x.y() / p_.radius)),
              static_cast<std::int64_t>(std::floor(x.z() / p_.radius)));
}

int PointRefiner::gather(std::size_t i, const Vec3& xi, double r, int reach, Vec3& s, Mat3& ss) const {
  const auto cx = static_cast<std::int64_t>(std::floor(xi.x() / p_.radius)),
             cy = static_cast<std::int64_t>(std::floor(xi.y() / p_.radius)),
             cz = static_cast<std::int64_t>(std::floor(xi.z() / p_.radius));
  const double r2 = r * r;
  s = Vec3::Zero();
  ss = Mat3::Zero();
  int n = 0;
  // The point's own cell first, then outwards, so a capped neighbourhood is the nearest one.
  static constexpr int kOrder[5] = {0, -1, 1, -2, 2};
  const int m = reach >= 2 ? 5 : 3;
  for (int iz = 0; iz < m; ++iz)
    for (int iy = 0; iy < m; ++iy)
      for (int ix = 0; ix < m; ++ix) {
        if (n >= p_.max_neighbours) return n;
        const std::uint64_t key = pack(cx + kOrder[ix], cy + kOrder[iy], cz + kOrder[iz]);
        auto it = std::lower_bound(cells_.begin(), cells_.end(), Cell{key, 0});
        for (; it != cells_.end() && it->key == key && n < p_.max_neighbours; ++it) {
          const std::uint32_t j = it->index;
          if (j == i) continue;
          // Moments about xi (small numbers: no cancellation in float-sized coordinates).
          const Vec3 d = pos(pts_[j]) - xi;
          if (d.squaredNorm() > r2) continue;
          s += d;
          ss += d * d.transpose();
          ++n;
        }
      }
  return n;
}

// The normal of the neighbourhood's least spread, when it is a surface patch (not a crease, a
// corner, a blob of noise or a thin strip): false otherwise.
bool PointRefiner::fit_normal(int n, const Vec3& s, const Mat3& ss, Vec3& normal, Vec3& mean) const {
  if (n < p_.min_neighbours) return false;
  mean = s / n;
  const Mat3 C = ss / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(C);
  const Vec3 ev = es.eigenvalues();  // ascending
  if (!(ev(1) > 0) || ev(0) > 0.3 * ev(1)) return false;
  normal = es.eigenvectors().col(0).normalized();
  return true;
}

void PointRefiner::refine_point(std::size_t i) {
  if (offsets_ && i == 0) offsets_->assign(pts_.size(), std::numeric_limits<float>::quiet_NaN());
  const Vec3 xi = pos(pts_[i]);
  Vec3 s, nn, mean;
  Mat3 ss;
  const int n = gather(i, xi, p_.radius, 1, s, ss);
  if (n < p_.min_neighbours) {
    drop_[i] = 1;
    ++st_.isolated;
  }
  bool wide = false;
  if (!fit_normal(n, s, ss, nn, mean)) {
    // Too few neighbours, or no patch at this scale (sparse matches along a strip): the wider
    // neighbourhood, else the triangle normal stays.
    if (p_.fallback_radius <= p_.radius) return;
    const int nw = gather(i, xi, std::min(p_.fallback_radius, 2 * p_.radius), 2, s, ss);
    if (!fit_normal(nw, s, ss, nn, mean)) return;
    wide = true;
  } else if (p_.max_plane_dist > 0 && std::abs(nn.dot(mean)) > p_.max_plane_dist) {
    drop_[i] = 2;
    ++st_.off_surface;
    return;
  }
  const Vec3 old(pts_[i].nx, pts_[i].ny, pts_[i].nz);
  if (nn.dot(old) < 0) nn = -nn;  // the side the cameras saw
  if (offsets_ && !wide) (*offsets_)[i] = static_cast<float>(nn.dot(mean));
  // In place: the fit of other points reads positions only.
  pts_[i].nx = static_cast<float>(nn.x()), pts_[i].ny = static_cast<float>(nn.y()), pts_[i].nz = static_cast<float>(nn.z());
  ++st_.refit;
  st_.refit_wide += wide;
}

StepState PointRefiner::step(const Budget& budget) {
  while (phase_ != Phase::done) {
    unit();
    if (budget.expired()) break;
  }
  return phase_ == Phase::done ? StepState::done : StepState::running;
}

void PointRefiner::unit() {
  const std::size_t n = pts_.size(), sort_chunk = static_cast<std::size_t>(std::max(1, p_.sort_chunk));
  switch (phase_) {
    case Phase::keys: {
      const std::size_t e = std::min(n, next_ + sort_chunk);
      for (; next_ < e; ++next_) cells_[next_] = {key_of(pos(pts_[next_])), static_cast<std::uint32_t>(next_)};
      if (next_ < n) return;
      next_ = 0;
      phase_ = Phase::runs;
      return;
    }
    case Phase::runs: {
      const std::size_t e = std::min(n, next_ + sort_chunk);
      std::sort(cells_.begin() + static_cast<std::ptrdiff_t>(next_), cells_.begin() + static_cast<std::ptrdiff_t>(e));
      next_ = e;
      if (next_ < n) return;
      width_ = sort_chunk;
      next_ = write_ = 0;
      if (width_ < n) merged_.resize(n);
      phase_ = width_ < n ? Phase::merge : Phase::refine;
      return;
    }
    case Phase::merge:
      return merge_unit();
    case Phase::refine: {
      const std::size_t e = std::min(n, next_ + static_cast<std::size_t>(std::max(1, p_.chunk)));
      for (; next_ < e; ++next_) refine_point(next_);
      if (next_ < n) return;
      next_ = write_ = 0;
      phase_ = p_.layers.enabled ? Phase::layers : Phase::compact;
      return;
    }
    case Phase::layers: {
      // One chunk of the check per unit: a budget that is always expired stops it after each.
      static constexpr Budget kOneChunk{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
      if (!layers_) layers_.emplace(std::span<const pc::OrientedPoint>(pts_.data(), n), p_.layers, mr_);
      if (layers_->step(kOneChunk) == StepState::running) return;
      st_.layers = layers_->stats();
      phase_ = Phase::compact;
      return;
    }
    case Phase::compact: {
      // Every point has been judged on the original cloud; now the dropped ones go (order kept).
      const std::size_t e = std::min(n, next_ + sort_chunk);
      for (; next_ < e; ++next_) {
        // Judged on the original cloud: pts_[next_] is read before anything is written over it.
        const bool layered = layers_ && layers_->drops(next_);
        st_.layered += layered;
        if (!layered && (drop_[next_] == 0 || (drop_[next_] == 1 && !p_.drop_isolated))) {
          if (offsets_ && offsets_->size() == n) (*offsets_)[write_] = (*offsets_)[next_];
          pts_[write_++] = pts_[next_];
        }
      }
      if (next_ < n) return;
      layers_.reset();  // it holds a span of the points, which now shrink
      pts_.resize(write_);
      if (offsets_ && offsets_->size() == n) offsets_->resize(write_);
      phase_ = Phase::done;
      return;
    }
    case Phase::done:
      return;
  }
}

// Bottom-up merge of sorted runs of width_ from cells_ into merged_, at most sort_chunk
// entries written per unit; the pass over, the buffers swap and the width doubles.
void PointRefiner::merge_unit() {
  const std::size_t n = cells_.size(), budget = static_cast<std::size_t>(std::max(1, p_.sort_chunk));
  for (std::size_t done = 0; done < budget && write_ < n;) {
    // The pair of runs write_ is in: [lo, mid) and [mid, hi).
    const std::size_t lo = write_ / (2 * width_) * (2 * width_);
    const std::size_t mid = std::min(n, lo + width_), hi = std::min(n, lo + 2 * width_);
    if (write_ == lo) left_ = lo, right_ = mid;
    for (; write_ < hi && done < budget; ++write_, ++done) {
      const bool take_left = right_ >= hi || (left_ < mid && !(cells_[right_] < cells_[left_]));
      merged_[write_] = take_left ? cells_[left_++] : cells_[right_++];
    }
  }
  if (write_ < n) return;
  cells_.swap(merged_);
  width_ *= 2;
  write_ = 0;
  if (width_ >= n) phase_ = Phase::refine;
}

}  // namespace magpie::model
