// Tracks = KLT chains joined by verified descriptor matches (union-find). A track that ends up
// with two different corners in one frame is ambiguous there: those observations are dropped
// rather than guessed.
#pragma once
#include <memory_resource>
#include <vector>

#include "algo/model/features.hpp"
#include "algo/model/pair_matcher.hpp"

namespace magpie::model {

struct Observation {
  std::int32_t frame;
  std::int32_t feat;
  float x, y;
};

struct Tracks {
  explicit Tracks(std::pmr::memory_resource* mr = std::pmr::get_default_resource())
      : start(mr), obs(mr), track_of(mr) {}
  std::pmr::vector<std::int32_t> start;  // observations of track t: obs[start[t] .. start[t+1])
  std::pmr::vector<Observation> obs;
  std::pmr::vector<std::pmr::vector<std::int32_t>> track_of;  // [frame][feature] -> track or -1
  int count() const { return start.empty() ? 0 : static_cast<int>(start.size()) - 1; }
  int length(int t) const { return start[static_cast<std::size_t>(t) + 1] - start[static_cast<std::size_t>(t)]; }
  const Observation* begin(int t) const { return obs.data() + start[static_cast<std::size_t>(t)]; }
  const Observation* end(int t) const { return obs.data() + start[static_cast<std::size_t>(t) + 1]; }
};

struct TrackStats {
  int tracks = 0;
  int observations = 0;
  int conflicts_dropped = 0;
};

TrackStats build_tracks(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches,
                        Tracks& out);

}  // namespace magpie::model
