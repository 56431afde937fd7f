#include "algo/model/track_builder.hpp"

#include <algorithm>
#include <numeric>

namespace magpie::model {
namespace {

std::int32_t find(std::vector<std::int32_t>& parent, std::int32_t x) {
  while (parent[static_cast<std::size_t>(x)] != x) {
    parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
    x = parent[static_cast<std::size_t>(x)];
  }
  return x;
}

}  // namespace

TrackStats build_tracks(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches,
                        Tracks& out) {
  TrackStats st;
  std::int32_t chains = 0;
  for (const FrameFeatures& f : frames)
    for (std::int32_t c : f.chain) chains = std::max(chains, c + 1);
  std::vector<std::int32_t> parent(static_cast<std::size_t>(chains));
  std::iota(parent.begin(), parent.end(), 0);
  for (const PairMatches& m : matches) {
    const FrameFeatures& fa = frames[static_cast<std::size_t>(m.a)];
    const FrameFeatures& fb = frames[static_cast<std::size_t>(m.b)];
    for (auto [i, j] : m.feats) {
      std::int32_t ra = find(parent, fa.chain[static_cast<std::size_t>(i)]);
      std::int32_t rb = find(parent, fb.chain[static_cast<std::size_t>(j)]);
      if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    }
  }
  // Gather (root, frame, feature) and sort by root then frame: one pass finds tracks and conflicts.
  struct Item {
    std::int32_t root, frame, feat;
  };
  std::vector<Item> items;
  for (std::size_t f = 0; f < frames.size(); ++f)
    for (int i = 0; i < frames[f].size(); ++i)
      items.push_back({find(parent, frames[f].chain[static_cast<std::size_t>(i)]), static_cast<std::int32_t>(f), i});
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.root != b.root ? a.root < b.root : a.frame < b.frame;
  });

  out.start.clear();
  out.obs.clear();
  out.track_of.clear();
  out.track_of.resize(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) out.track_of[f].assign(frames[f].px.size(), -1);
  out.start.push_back(0);
  std::size_t i = 0;
  while (i < items.size()) {
    std::size_t j = i;
    while (j < items.size() && items[j].root == items[i].root) ++j;
    std::int32_t t = static_cast<std::int32_t>(out.start.size()) - 1;
    std::size_t first = out.obs.size();
    for (std::size_t k = i; k < j; ++k) {
      bool dup = (k > i && items[k - 1].frame == items[k].frame) || (k + 1 < j && items[k + 1].frame == items[k].frame);
      if (dup) {
        ++st.conflicts_dropped;
        continue;
      }
      const cv::Point2f& p = frames[static_cast<std::size_t>(items[k].frame)].px[static_cast<std::size_t>(items[k].feat)];
      out.obs.push_back({items[k].frame, items[k].feat, p.x, p.y});
    }
    if (out.obs.size() - first < 2) {
      out.obs.resize(first);
    } else {
      for (std::size_t k = first; k < out.obs.size(); ++k)
        out.track_of[static_cast<std::size_t>(out.obs[k].frame)][static_cast<std::size_t>(out.obs[k].feat)] = t;
      out.start.push_back(static_cast<std::int32_t>(out.obs.size()));
    }
    i = j;
  }
  st.tracks = out.count();
  st.observations = static_cast<int>(out.obs.size());
  return st;
}

}  // namespace magpie::model
