#include "algo/model/desk_segment.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/Eigenvalues>

namespace magpie::model {
namespace {

Vec3 pos(const pc::OrientedPoint& q) { return Vec3(q.x, q.y, q.z); }

}  // namespace

DeskSegmenter::DeskSegmenter(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p,
                             std::pmr::memory_resource* mr)
    : pts_(pts), object_(object), p_(p), mr_(mr), sample_(mr), rng_(p.seed) {}

StepState DeskSegmenter::step(const Budget& budget) {
  while (phase_ != Phase::done) {
    unit();
    if (budget.expired()) break;
  }
  return phase_ == Phase::done ? StepState::done : StepState::running;
}

void DeskSegmenter::unit() {
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk_points));
  switch (phase_) {
    case Phase::count: {
      // The fit sees an even sample of the points near the object (its cost is bounded by it):
      // count them first, so the sample is taken without a copy of them all.
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_) near_ += (pos(pts_[next_]) - object_).norm() < p_.fit_radius;
      if (next_ < pts_.size()) return;
      stride_ = std::max<std::size_t>(1, near_ / static_cast<std::size_t>(std::max(1, p_.sample)));
      sample_.reserve((near_ + stride_ - 1) / stride_);  // exactly: the arena does not free
      next_ = 0;
      near_ = 0;  // now: the near points passed so far
      phase_ = Phase::sample;
      return;
    }
    case Phase::sample: {
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_) {
        const Vec3 x = pos(pts_[next_]);
        if ((x - object_).norm() >= p_.fit_radius) continue;
        if (near_++ % stride_ == 0) sample_.push_back(x);
      }
      if (next_ < pts_.size()) return;
      next_ = 0;
      phase_ = sample_.size() >= 3 ? Phase::ransac : Phase::refit;
      return;
    }
    case Phase::ransac:
      return ransac_unit();
    case Phase::refit:
      refit();
      phase_ = Phase::crop;
      return;
    case Phase::crop: {
      // Stable compaction, as std::remove_if, a chunk at a time.
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_)
        if (!off(pts_[next_])) pts_[write_++] = pts_[next_];
      if (next_ < pts_.size()) return;
      st_.kept = static_cast<long>(write_);
      st_.removed = static_cast<long>(pts_.size() - write_);
      pts_.resize(write_);
      phase_ = found_ && p_.parts.cell_m > 0 ? Phase::parts : Phase::done;
      return;
    }
    case Phase::parts: {
      if (!parts_) {
        const DeskFrame desk{best_n_, best_d_, foot_obj_, p_.radius, p_.max_height};
        parts_.emplace(std::span<pc::OrientedPoint>(pts_), desk, p_.parts, mr_);
      }
      if (!parts_->advance()) return;
      pts_.resize(parts_->size());
      st_.parts = parts_->stats();
      st_.kept -= st_.parts.removed;
      st_.removed += st_.parts.removed;
      phase_ = Phase::done;
      return;
    }
    case Phase::done:
      return;
  }
}

void DeskSegmenter::ransac_unit() {
  const int per_unit = std::max<int>(1, p_.chunk_evaluations / static_cast<int>(std::max<std::size_t>(1, sample_.size())));
  std::uniform_int_distribution<std::size_t> pick(0, sample_.size() - 1);
  for (int k = 0; k < per_unit && iteration_ < p_.iterations; ++k, ++iteration_) {
    const Vec3 &a = sample_[pick(rng_)], &b = sample_[pick(rng_)], &c = sample_[pick(rng_)];
    Vec3 n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    // Orient the plane towards the object (the object stands on the desk, so its position is
    // on the desk's upper side); with up known, that side must also be up: a face of the
    // object above its centre (a box top) is no desk.
    if (n.dot(object_ - a) < 0) n = -n;
    const double d = -n.dot(a);
    if (n.dot(object_) + d < p_.min_object_height) continue;
    if (p_.up.norm() > 0 && n.dot(p_.up.normalized()) < std::cos(p_.max_tilt_deg * M_PI / 180)) continue;
    long count = 0, below = 0;
    for (const Vec3& x : sample_) {
      const double h = n.dot(x) + d;
      count += std::abs(h) < p_.plane_tol;
      below += h < -p_.below_margin;
    }
    if (static_cast<double>(below) > p_.max_below * static_cast<double>(count)) continue;
    if (count > best_) best_ = count, best_n_ = n, best_d_ = d;
  }
  if (iteration_ >= p_.iterations) phase_ = Phase::refit;
}

void DeskSegmenter::refit() {
  found_ = sample_.size() >= 3 && best_ >= p_.min_inlier_fraction * static_cast<double>(sample_.size());
  if (found_) {
    // Least-squares refit on the inliers (centroid + smallest principal axis).
    Vec3 mean = Vec3::Zero();
    long n = 0;
    for (const Vec3& x : sample_)
      if (std::abs(best_n_.dot(x) + best_d_) < p_.plane_tol) mean += x, ++n;
    mean /= static_cast<double>(std::max(1L, n));
    Mat3 C = Mat3::Zero();
    for (const Vec3& x : sample_)
      if (std::abs(best_n_.dot(x) + best_d_) < p_.plane_tol) C += (x - mean) * (x - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    Vec3 nn = es.eigenvectors().col(0).normalized();
    if (nn.dot(best_n_) < 0) nn = -nn;
    best_n_ = nn;
    best_d_ = -nn.dot(mean);
    // The object's side, as in the hypotheses: where its position is.
    if (best_n_.dot(object_) + best_d_ < 0) best_n_ = -best_n_, best_d_ = -best_d_;
    st_.plane_found = true;
    st_.normal = best_n_;
    st_.offset = best_d_;
    st_.plane_inliers = best_;
  }
  foot_obj_ = object_ - (best_n_.dot(object_) + best_d_) * best_n_;
}

bool DeskSegmenter::off(const pc::OrientedPoint& q) const {
  const Vec3 x = pos(q);
  if (!found_) return (x - object_).norm() > p_.radius;
  const double h = best_n_.dot(x) + best_d_;
  if (h < p_.above_margin || h > p_.max_height) return true;
  return ((x - h * best_n_) - foot_obj_).norm() > p_.radius;
}

DeskSegmentStats segment_on_desk(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p) {
  DeskSegmenter s(pts, object, p);
  while (s.step(Budget::unlimited()) == StepState::running) {
  }
  return s.stats();
}

}  // namespace magpie::model
