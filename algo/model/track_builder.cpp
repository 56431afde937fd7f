#include "algo/model/track_builder.hpp"

#include <algorithm>
#include <numeric>

namespace magpie::model {

TrackBuilder::TrackBuilder(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches, Tracks& out,
                           int chunk)
    : frames_(frames), matches_(matches), out_(out), chunk_(static_cast<std::size_t>(std::max(1, chunk))) {}

std::int32_t TrackBuilder::find(std::int32_t x) {
  while (parent_[static_cast<std::size_t>(x)] != x) {
    parent_[static_cast<std::size_t>(x)] = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(x)])];
    x = parent_[static_cast<std::size_t>(x)];
  }
  return x;
}

// Walks every feature in frame order, a chunk at a time: counts each root's features, or
// places each feature at its root's next slot.
bool TrackBuilder::frames_pass(bool place) {
  std::size_t budget = chunk_;
  while (f_ < frames_.size() && budget > 0) {
    const FrameFeatures& fr = frames_[f_];
    const std::size_t n = fr.chain.size(), e = std::min(n, i_ + budget);
    for (std::size_t i = i_; i < e; ++i) {
      const std::int32_t r = find(fr.chain[i]);
      if (place) {
        const std::size_t k = static_cast<std::size_t>(offset_[static_cast<std::size_t>(r)]++);
        items_[k] = {static_cast<std::int32_t>(f_), static_cast<std::int32_t>(i)};
        root_of_[k] = r;
      } else {
        ++offset_[static_cast<std::size_t>(r) + 1];
      }
    }
    budget -= e - i_;
    i_ = e;
    if (i_ == n) ++f_, i_ = 0;
  }
  if (f_ < frames_.size()) return true;
  f_ = 0, i_ = 0;
  return false;
}

bool TrackBuilder::step_unit() {
  switch (phase_) {
    case Phase::chains: {
      const std::size_t e = std::min(frames_.size(), f_ + std::max<std::size_t>(1, chunk_ / 2000));
      for (; f_ < e; ++f_)
        for (std::int32_t c : frames_[f_].chain) chains_ = std::max(chains_, c + 1);
      if (f_ < frames_.size()) return false;
      f_ = 0;
      parent_.resize(static_cast<std::size_t>(chains_));
      std::iota(parent_.begin(), parent_.end(), 0);
      phase_ = Phase::unite;
      return false;
    }
    case Phase::unite: {
      std::size_t budget = chunk_;
      while (f_ < matches_.size() && budget > 0) {
        const PairMatches& m = matches_[f_];
        const FrameFeatures& fa = frames_[static_cast<std::size_t>(m.a)];
        const FrameFeatures& fb = frames_[static_cast<std::size_t>(m.b)];
        const std::size_t e = std::min(m.feats.size(), i_ + budget);
        for (std::size_t k = i_; k < e; ++k) {
          auto [i, j] = m.feats[k];
          const std::int32_t ra = find(fa.chain[static_cast<std::size_t>(i)]);
          const std::int32_t rb = find(fb.chain[static_cast<std::size_t>(j)]);
          if (ra != rb) parent_[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
        }
        budget -= e - i_;
        i_ = e;
        if (i_ == m.feats.size()) ++f_, i_ = 0;
      }
      if (f_ < matches_.size()) return false;
      f_ = 0, i_ = 0;
      offset_.assign(static_cast<std::size_t>(chains_) + 1, 0);
      phase_ = Phase::count;
      return false;
    }
    case Phase::count:
      if (frames_pass(false)) return false;
      phase_ = Phase::offsets;
      return false;
    case Phase::offsets: {
      // Running sum over the roots, a chunk at a time.
      const std::size_t e = std::min(offset_.size(), std::max<std::size_t>(1, i_) + chunk_);
      for (std::size_t r = std::max<std::size_t>(1, i_); r < e; ++r) offset_[r] += offset_[r - 1];
      i_ = e;
      if (i_ < offset_.size()) return false;
      i_ = 0;
      items_.reserve(static_cast<std::size_t>(offset_.back()));
      root_of_.reserve(items_.capacity());
      phase_ = Phase::grow;
      return false;
    }
    case Phase::grow: {
      // The sort's arrays grow a chunk at a time (at 150000 features, sizing them in one unit
      // took 3-6 ms of zeroing and page faults).
      const std::size_t n = static_cast<std::size_t>(offset_.back()), e = std::min(n, items_.size() + chunk_);
      items_.resize(e);
      root_of_.resize(e);
      if (e < n) return false;
      out_.start.clear();
      out_.obs.clear();
      out_.track_of.clear();
      out_.track_of.resize(frames_.size());
      out_.obs.reserve(items_.size());
      phase_ = Phase::place;
      return false;
    }
    case Phase::place:
      if (frames_pass(true)) return false;
      for (std::size_t f = 0; f < frames_.size(); ++f) out_.track_of[f].assign(frames_[f].px.size(), -1);
      out_.start.push_back(0);
      phase_ = Phase::emit;
      return false;
    case Phase::emit: {
      // Runs of one root are one track; a frame seen twice in a run is a conflict.
      std::size_t i = i_;
      const std::size_t stop = std::min(items_.size(), i_ + chunk_);
      while (i < stop) {
        std::size_t j = i;
        while (j < items_.size() && root_of_[j] == root_of_[i]) ++j;
        const std::int32_t t = static_cast<std::int32_t>(out_.start.size()) - 1;
        const std::size_t first = out_.obs.size();
        for (std::size_t k = i; k < j; ++k) {
          const bool dup = (k > i && items_[k - 1].frame == items_[k].frame) || (k + 1 < j && items_[k + 1].frame == items_[k].frame);
          if (dup) {
            ++st_.conflicts_dropped;
            continue;
          }
          const cv::Point2f& p = frames_[static_cast<std::size_t>(items_[k].frame)].px[static_cast<std::size_t>(items_[k].feat)];
          out_.obs.push_back({items_[k].frame, items_[k].feat, p.x, p.y});
        }
        if (out_.obs.size() - first < 2) {
          out_.obs.resize(first);
        } else {
          for (std::size_t k = first; k < out_.obs.size(); ++k)
            out_.track_of[static_cast<std::size_t>(out_.obs[k].frame)][static_cast<std::size_t>(out_.obs[k].feat)] = t;
          out_.start.push_back(static_cast<std::int32_t>(out_.obs.size()));
        }
        i = j;
      }
      i_ = i;
      if (i_ < items_.size()) return false;
      st_.tracks = out_.count();
      st_.observations = static_cast<int>(out_.obs.size());
      std::vector<Item>().swap(items_);
      std::vector<std::int32_t>().swap(root_of_);
      phase_ = Phase::done;
      return true;
    }
    case Phase::done:
      return true;
  }
  return true;
}

TrackStats build_tracks(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches,
                        Tracks& out) {
  TrackBuilder b(frames, matches, out);
  while (!b.step_unit()) {
  }
  return b.stats();
}

}  // namespace magpie::model
