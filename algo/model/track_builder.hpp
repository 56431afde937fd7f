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

// Building the tracks as a resumable machine: each step_unit() handles at most `chunk`
// features, matches or chains (union of the matches, then a counting sort of every feature by
// its track's root, which keeps frame order within a track, then the tracks written out), so a
// background job can give the tick back within a few ms; 134 frames hold some 150000 features.
// frames, matches and out must stay alive and unchanged until done.
class TrackBuilder {
 public:
  TrackBuilder(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches, Tracks& out,
               int chunk = 5000);
  bool step_unit();  // true when done
  const TrackStats& stats() const { return st_; }

 private:
  enum class Phase { chains, unite, count, offsets, grow, place, emit, done };
  std::int32_t find(std::int32_t x);
  bool frames_pass(bool place);  // one chunk of the count or place pass; false when the pass is over

  const std::vector<FrameFeatures>& frames_;
  const std::vector<PairMatches>& matches_;
  Tracks& out_;
  std::size_t chunk_;
  Phase phase_ = Phase::chains;
  TrackStats st_;
  std::size_t f_ = 0, i_ = 0;    // frame and feature (or match pair and match) of the pass
  std::int32_t chains_ = 0;
  std::vector<std::int32_t> parent_, offset_;
  struct Item {
    std::int32_t frame, feat;
  };
  std::vector<Item> items_;      // every feature, grouped by root, frame order within a root
  std::vector<std::int32_t> root_of_;  // per item in the sorted order
};

TrackStats build_tracks(const std::vector<FrameFeatures>& frames, const std::vector<PairMatches>& matches,
                        Tracks& out);

}  // namespace magpie::model
