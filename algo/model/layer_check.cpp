#include "algo/model/layer_check.hpp"

#include "algo/model/cell_key.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace magpie::model {
namespace {

using cells::hash;
using cells::pack;
using cells::unpack;

Vec3 pos(const pc::OrientedPoint& q) { return Vec3(q.x, q.y, q.z); }
Vec3 nrm(const pc::OrientedPoint& q) { return Vec3(q.nx, q.ny, q.nz); }

}  // namespace


LayerCheck::LayerCheck(std::span<const pc::OrientedPoint> pts, const LayerCheckParams& p, std::pmr::memory_resource* mr)
    : pts_(pts), p_(p), slots_(mr), marked_(mr) {
  if (!p.enabled || pts.empty() || !(p.cell > 0) || !(p.max_gap > p.min_gap)) {
    done_ = true;
    return;
  }
  // Points share cells: 10-20 to a 2 mm cell on a merged dense surface (the built-in box's
  // 131k points fill 8.5k cells), so a slot for every fourth point leaves room to spare.
  const std::size_t cap = std::bit_ceil(std::max<std::size_t>(4096, pts.size() / 4));
  slots_.resize(cap);
  mask_ = cap - 1;
}

std::uint64_t LayerCheck::key_of(const Vec3& x) const { return cells::key_of(x, p_.cell); }

std::size_t LayerCheck::find(std::uint64_t key) const {
  for (std::uint64_t h = hash(key) & mask_;; h = (h + 1) & mask_) {
    const Slot& s = slots_[h];
    if (s.key == key) return h;
    if (s.key == 0) return kNone;
  }
}

LayerCheck::Slot* LayerCheck::insert(std::uint64_t key) {
  for (std::uint64_t h = hash(key) & mask_;; h = (h + 1) & mask_) {
    Slot& s = slots_[h];
    if (s.key == key) return &s;
    if (s.key == 0) {
      // Keep the table at most 7/8 full (probes stay short); past that the check is skipped.
      if (static_cast<std::size_t>(st_.cells) >= slots_.size() - slots_.size() / 8) return nullptr;
      s.key = key;
      ++st_.cells;
      return &s;
    }
  }
}

bool LayerCheck::direction(const Slot& s, Vec3& m) const {
  if (s.count < 2) return false;
  const Vec3 sum(s.n[0], s.n[1], s.n[2]);
  const double len = sum.norm();
  if (len < p_.min_coherence * s.count) return false;
  m = sum / len;
  return true;
}

template <class F>
bool LayerCheck::for_each_neighbour(std::uint64_t key, F&& f) const {
  std::int64_t cx, cy, cz;
  unpack(key, cx, cy, cz);
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const std::size_t s = find(pack(cx + dx, cy + dy, cz + dz));
        if (s != kNone && f(s)) return true;
      }
  return false;
}

long LayerCheck::support(std::uint64_t key, const Vec3& m) const {
  long total = 0;
  for_each_neighbour(key, [&](std::size_t s) {
    Vec3 d;
    if (direction(slots_[s], d) && d.dot(m) > p_.cos_agree) total += slots_[s].count;
    return false;
  });
  return total;
}

void LayerCheck::mark(std::size_t slot) {
  if (slots_[slot].marked == kMarked) return;
  slots_[slot].marked = kMarked;
  ++st_.cells_marked;
  marked_.push_back(slot);
}

void LayerCheck::judge(Slot& c) {
  Vec3 m;
  if (!direction(c, m)) return;
  const Vec3 x = Vec3(c.x[0], c.x[1], c.x[2]) / c.count;
  // Probe in front only: a pair of layers is met from its back one, once.
  const int probes = std::max(1, static_cast<int>(std::ceil((p_.max_gap - p_.min_gap) / (0.5 * p_.cell))));
  std::uint64_t last = 0;
  for (int k = 0; k <= probes; ++k) {
    const double t = p_.min_gap + (p_.max_gap - p_.min_gap) * k / probes;
    const std::uint64_t qk = key_of(x + t * m);
    if (qk == last || qk == c.key) continue;
    last = qk;
    const std::size_t qi = find(qk);
    Vec3 mq;
    if (qi == kNone || !direction(slots_[qi], mq) || mq.dot(m) <= p_.cos_agree) continue;
    ++st_.pairs;
    const long s_back = support(c.key, m), s_front = support(qk, m);
    if (s_front < p_.support_ratio * s_back) mark(qi);
    else if (s_back < p_.support_ratio * s_front) mark(static_cast<std::size_t>(&c - slots_.data()));
  }
}

StepState LayerCheck::step(const Budget& budget) {
  if (done_) return StepState::done;
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, p_.chunk));
  while (next_point_ < pts_.size()) {
    const std::size_t end = std::min(pts_.size(), next_point_ + chunk);
    for (; next_point_ < end; ++next_point_) {
      const pc::OrientedPoint& q = pts_[next_point_];
      Slot* s = insert(key_of(pos(q)));
      if (!s) {
        st_.skipped = true;
        done_ = true;
        return StepState::done;
      }
      ++s->count;
      s->n[0] += q.nx, s->n[1] += q.ny, s->n[2] += q.nz;
      s->x[0] += q.x, s->x[1] += q.y, s->x[2] += q.z;
    }
    if (budget.expired()) return StepState::running;
  }
  while (next_slot_ < slots_.size()) {
    const std::size_t end = std::min(slots_.size(), next_slot_ + 4 * chunk);
    for (; next_slot_ < end; ++next_slot_)
      if (slots_[next_slot_].key != 0) judge(slots_[next_slot_]);
    if (budget.expired() && next_slot_ < slots_.size()) return StepState::running;
  }
  // A wrong sheet's rim cells hold too few points to be judged: with `rim`, its marked cells'
  // neighbours are looked at point by point in drops().
  while (p_.rim && next_marked_ < marked_.size()) {
    const std::size_t end = std::min(marked_.size(), next_marked_ + chunk / 32 + 1);
    for (; next_marked_ < end; ++next_marked_)
      for_each_neighbour(slots_[marked_[next_marked_]].key, [&](std::size_t s) {
        if (slots_[s].marked == kNone8) slots_[s].marked = kNearMarked;
        return false;
      });
    if (budget.expired() && next_marked_ < marked_.size()) return StepState::running;
  }
  done_ = true;
  return StepState::done;
}

bool LayerCheck::drops(std::size_t i) const {
  if (slots_.empty() || !done_ || st_.skipped || i >= pts_.size()) return false;
  const Vec3 x = pos(pts_[i]), n = nrm(pts_[i]);
  const std::size_t s = find(key_of(x));
  if (s == kNone || slots_[s].marked == kNone8) return false;
  Vec3 m;
  if (slots_[s].marked == kMarked) return direction(slots_[s], m) && n.dot(m) > p_.cos_agree;
  if (!p_.rim) return false;
  // Next to a marked cell: dropped when it lies in that cell's sheet (same facing, within a
  // quarter of the gap of its plane); the true surface is a gap behind or in front.
  return for_each_neighbour(slots_[s].key, [&](std::size_t q) {
    if (slots_[q].marked != kMarked || !direction(slots_[q], m) || n.dot(m) <= p_.cos_agree) return false;
    const Vec3 centre = Vec3(slots_[q].x[0], slots_[q].x[1], slots_[q].x[2]) / slots_[q].count;
    return std::abs((x - centre).dot(m)) < 0.25 * p_.min_gap;
  });
}

}  // namespace magpie::model
