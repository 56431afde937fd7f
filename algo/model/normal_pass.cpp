#include "algo/model/normal_pass.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <cmath>

#include "algo/model/cell_key.hpp"

namespace magpie::model {

NormalPass::NormalPass(std::pmr::vector<pc::OrientedPoint>& pts, const NormalPassParams& p, std::pmr::memory_resource* mr)
    : pts_(pts), p_(p), slots_(mr) {
  st_.points = static_cast<long>(pts.size());
  if (!p.enabled || pts.empty() || !(p.cell_m > 0)) {
    phase_ = Phase::done;
    return;
  }
  // 10-40 points share a 4 mm cell of a merged dense surface: a slot for every eighth point
  // leaves the table at most half full.
  const std::size_t cap = std::bit_ceil(std::max<std::size_t>(4096, pts.size() / 8));
  slots_.resize(cap);
  mask_ = cap - 1;
}

std::size_t NormalPass::find(std::uint64_t key) const {
  for (std::uint64_t h = cells::hash(key) & mask_;; h = (h + 1) & mask_) {
    const Slot& s = slots_[h];
    if (s.key == key) return h;
    if (s.key == 0) return slots_.size();
  }
}

NormalPass::Slot* NormalPass::insert(std::uint64_t key) {
  for (std::uint64_t h = cells::hash(key) & mask_;; h = (h + 1) & mask_) {
    Slot& s = slots_[h];
    if (s.key == key) return &s;
    if (s.key == 0) {
      if (static_cast<std::size_t>(st_.cells) >= slots_.size() - slots_.size() / 8) return nullptr;  // 7/8 full
      s.key = key;
      ++st_.cells;
      return &s;
    }
  }
}

Vec3 NormalPass::corner(std::uint64_t key) const {
  std::int64_t cx, cy, cz;
  cells::unpack(key, cx, cy, cz);
  return p_.cell_m * Vec3(static_cast<double>(cx), static_cast<double>(cy), static_cast<double>(cz));
}

// The block's moments about this cell's corner (each cell's shifted by the corner offset d:
// sum (y + d) = s + n d, sum (y + d)(y + d)^T = ss + s d^T + d s^T + n d d^T), then its normal.
void NormalPass::fit(Slot& c) const {
  std::int64_t cx, cy, cz;
  cells::unpack(c.key, cx, cy, cz);
  double n = 0;
  Vec3 s = Vec3::Zero();
  Mat3 ss = Mat3::Zero();
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const std::size_t k = find(cells::pack(cx + dx, cy + dy, cz + dz));
        if (k >= slots_.size()) continue;
        const Slot& o = slots_[k];
        const Vec3 d = p_.cell_m * Vec3(dx, dy, dz);
        const Vec3 os(o.s[0], o.s[1], o.s[2]);
        Mat3 oss;
        oss << o.ss[0], o.ss[1], o.ss[2], o.ss[1], o.ss[3], o.ss[4], o.ss[2], o.ss[4], o.ss[5];
        n += o.count;
        s += os + o.count * d;
        ss += oss + os * d.transpose() + d * os.transpose() + o.count * d * d.transpose();
      }
  if (n < p_.min_points) return;
  const Vec3 mean = s / n;
  const Mat3 C = ss / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(C);
  const Vec3 ev = es.eigenvalues();  // ascending
  if (!(ev(1) > 0) || ev(0) > p_.max_flatness * ev(1)) return;
  const Vec3 m = es.eigenvectors().col(0).normalized();
  if (!m.allFinite()) return;
  for (int k = 0; k < 3; ++k) c.n[k] = static_cast<float>(m(k));
  c.fitted = 1;
}

StepState NormalPass::step(const Budget& budget) {
  while (phase_ != Phase::done) {
    unit();
    if (budget.expired()) break;
  }
  return phase_ == Phase::done ? StepState::done : StepState::running;
}

void NormalPass::unit() {
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk));
  switch (phase_) {
    case Phase::bin: {
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_) {
        const pc::OrientedPoint& q = pts_[next_];
        const Vec3 x(q.x, q.y, q.z);
        const std::uint64_t key = cells::key_of(x, p_.cell_m);
        Slot* c = insert(key);
        if (!c) {
          st_.skipped = true;
          continue;
        }
        const Vec3 y = x - corner(key);  // within the cell: small numbers, float is enough
        ++c->count;
        for (int k = 0; k < 3; ++k) c->s[k] += static_cast<float>(y(k));
        c->ss[0] += static_cast<float>(y.x() * y.x());
        c->ss[1] += static_cast<float>(y.x() * y.y());
        c->ss[2] += static_cast<float>(y.x() * y.z());
        c->ss[3] += static_cast<float>(y.y() * y.y());
        c->ss[4] += static_cast<float>(y.y() * y.z());
        c->ss[5] += static_cast<float>(y.z() * y.z());
      }
      if (next_ < pts_.size()) return;
      next_ = 0;
      phase_ = Phase::fit;
      return;
    }
    case Phase::fit: {
      // A slot's fit costs about 8 points' binning: fewer slots per unit.
      const std::size_t e = std::min(slots_.size(), next_ + std::max<std::size_t>(1, chunk / 8));
      for (; next_ < e; ++next_)
        if (slots_[next_].key != 0) {
          fit(slots_[next_]);
          st_.fitted_cells += slots_[next_].fitted;
        }
      if (next_ < slots_.size()) return;
      next_ = 0;
      phase_ = Phase::write;
      return;
    }
    case Phase::write: {
      const double cos_turn = p_.max_turn_deg > 0 ? std::cos(deg2rad(p_.max_turn_deg)) : -2.0;
      const std::size_t e = std::min(pts_.size(), next_ + chunk);
      for (; next_ < e; ++next_) {
        pc::OrientedPoint& q = pts_[next_];
        const std::size_t k = find(cells::key_of(Vec3(q.x, q.y, q.z), p_.cell_m));
        if (k >= slots_.size() || !slots_[k].fitted) continue;
        const Slot& c = slots_[k];
        Vec3 m(c.n[0], c.n[1], c.n[2]);
        const Vec3 old(q.nx, q.ny, q.nz);
        if (m.dot(old) < 0) m = -m;  // the side the cameras saw
        if (m.dot(old) < cos_turn * old.norm()) {
          ++st_.turned_away;
          continue;
        }
        q.nx = static_cast<float>(m.x()), q.ny = static_cast<float>(m.y()), q.nz = static_cast<float>(m.z());
        ++st_.changed;
      }
      if (next_ < pts_.size()) return;
      phase_ = Phase::done;
      return;
    }
    case Phase::done:
      return;
  }
}

}  // namespace magpie::model
