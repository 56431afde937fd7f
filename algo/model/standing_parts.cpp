#include "algo/model/standing_parts.hpp"

#include <algorithm>
#include <cmath>

namespace magpie::model {
namespace {

// A grid beyond this many cells (a crop far larger than an object's) is not built: the pass
// then keeps every point rather than take an unbounded share of the arena.
constexpr long kMaxCells = 4'000'000;

}  // namespace

StandingParts::StandingParts(std::span<pc::OrientedPoint> pts, const DeskFrame& desk,
                             const StandingPartsParams& p, std::pmr::memory_resource* mr)
    : pts_(pts), desk_(desk), p_(p), count_(mr), part_(mr), queue_(mr), part_points_(mr), part_low_(mr), keep_(mr) {
  const Vec3 n = desk_.normal.normalized();
  desk_.normal = n;
  u_ = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
  v_ = n.cross(u_);
  write_ = pts_.size();  // until the pass runs, every point is kept
  if (!(p_.cell_m > 0) || !(desk_.radius > 0) || !(desk_.height > 0)) {
    phase_ = Phase::done;
    return;
  }
  nu_ = nv_ = static_cast<int>(std::ceil(2 * desk_.radius / p_.cell_m)) + 1;
  nh_ = static_cast<int>(std::ceil(desk_.height / p_.cell_m)) + 1;
  const long cells = static_cast<long>(nu_) * nv_ * nh_;
  if (cells > kMaxCells) {
    phase_ = Phase::done;
    return;
  }
  count_.assign(static_cast<std::size_t>(cells), 0);
  part_.assign(static_cast<std::size_t>(cells), -1);
}

int StandingParts::cell_of(const pc::OrientedPoint& q) const {
  const Vec3 x(q.x, q.y, q.z);
  const Vec3 d = x - desk_.foot;
  const double h = desk_.normal.dot(x) + desk_.offset;
  const int iu = static_cast<int>(std::floor((d.dot(u_) + desk_.radius) / p_.cell_m));
  const int iv = static_cast<int>(std::floor((d.dot(v_) + desk_.radius) / p_.cell_m));
  const int ih = static_cast<int>(std::floor(h / p_.cell_m));
  if (iu < 0 || iv < 0 || ih < 0 || iu >= nu_ || iv >= nv_ || ih >= nh_) return -1;
  return (iu * nv_ + iv) * nh_ + ih;
}

bool StandingParts::advance() {
  if (phase_ != Phase::done) unit();
  return phase_ == Phase::done;
}

StepState StandingParts::step(const Budget& budget) {
  while (phase_ != Phase::done) {
    unit();
    if (budget.expired()) break;
  }
  return phase_ == Phase::done ? StepState::done : StepState::running;
}

void StandingParts::unit() {
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk_points));
  switch (phase_) {
    case Phase::bin: {
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_)
        if (const int c = cell_of(pts_[next_]); c >= 0) ++count_[static_cast<std::size_t>(c)];
      if (next_ < pts_.size()) return;
      write_ = 0;
      // Exactly what the labelling needs (the arena does not free): one queue entry and at
      // most one part per occupied cell.
      const auto occupied = static_cast<std::size_t>(std::count_if(count_.begin(), count_.end(), [](std::int32_t k) { return k > 0; }));
      queue_.reserve(occupied);
      part_points_.reserve(occupied);
      part_low_.reserve(occupied);
      next_ = 0;
      phase_ = Phase::label;
      return;
    }
    case Phase::label:
      return label_unit();
    case Phase::decide: {
      const auto largest = std::max_element(part_points_.begin(), part_points_.end()) - part_points_.begin();
      keep_.assign(part_points_.size(), 0);
      for (std::size_t i = 0; i < part_points_.size(); ++i) {
        const bool stands = part_low_[i] * p_.cell_m <= p_.support_m;
        keep_[i] = static_cast<std::uint8_t>(static_cast<long>(i) == largest || stands);
        st_.kept_parts += keep_[i];
      }
      st_.parts = static_cast<int>(part_points_.size());
      phase_ = Phase::compact;
      return;
    }
    case Phase::compact: {
      // Stable compaction, a chunk at a time; points outside the grid are not judged here.
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_) {
        const int c = cell_of(pts_[next_]);
        if (c < 0 || keep_[static_cast<std::size_t>(part_[static_cast<std::size_t>(c)])]) pts_[write_++] = pts_[next_];
      }
      if (next_ < pts_.size()) return;
      st_.removed = static_cast<long>(pts_.size() - write_);
      phase_ = Phase::done;
      return;
    }
    case Phase::done:
      return;
  }
}

void StandingParts::label_unit() {
  const int k = std::max(1, p_.link_cells);
  const auto cells = static_cast<int>(count_.size());
  for (int visits = 0; visits < std::max(1, p_.chunk_cells); ++visits) {
    if (head_ >= queue_.size()) {
      // The open part is complete: start the next one at the next unlabelled occupied cell.
      queue_.clear();
      head_ = 0;
      while (scan_ < cells && (count_[static_cast<std::size_t>(scan_)] == 0 || part_[static_cast<std::size_t>(scan_)] >= 0))
        ++scan_;
      if (scan_ >= cells) {
        phase_ = Phase::decide;
        return;
      }
      part_[static_cast<std::size_t>(scan_)] = static_cast<std::int32_t>(part_points_.size());
      part_points_.push_back(count_[static_cast<std::size_t>(scan_)]);
      part_low_.push_back(scan_ % nh_);
      queue_.push_back(scan_);
    }
    const int c = queue_[head_++];
    const std::int32_t id = part_[static_cast<std::size_t>(c)];
    const int ih = c % nh_, iv = (c / nh_) % nv_, iu = c / (nh_ * nv_);
    for (int a = std::max(0, iu - k); a <= std::min(nu_ - 1, iu + k); ++a)
      for (int b = std::max(0, iv - k); b <= std::min(nv_ - 1, iv + k); ++b)
        for (int h = std::max(0, ih - k); h <= std::min(nh_ - 1, ih + k); ++h) {
          const auto m = static_cast<std::size_t>((a * nv_ + b) * nh_ + h);
          if (count_[m] == 0 || part_[m] >= 0) continue;
          part_[m] = id;
          part_points_[static_cast<std::size_t>(id)] += count_[m];
          part_low_[static_cast<std::size_t>(id)] = std::min(part_low_[static_cast<std::size_t>(id)], h);
          queue_.push_back(static_cast<std::int32_t>(m));
        }
  }
}

}  // namespace magpie::model
