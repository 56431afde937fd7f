// The whole modeling pipeline as one resumable job: step(budget) does units of work (one
// frame tracked, one pair matched, one view registered, one dense pair) until the budget's
// deadline, then returns; the next call resumes. The same object serves the CLI (one long
// budget, progress bar between slices) and the firmware's background task.
//
// Stages: track (KLT + ORB per frame) -> match (descriptor matches within a window of
// following frames) -> tracks (union-find) -> sfm (incremental, or from given poses) ->
// loop (match registered views that the poses say look at the same side but were never
// matched; then re-triangulate and adjust again) -> dense (close pairs) -> done.
//
// Memory: every container the job keeps is drawn from the given Arena (the board's modeling
// arena); OpenCV's internal temporaries (pyramids, matcher buffers) and the two frames of the
// pair in hand are outside it. Exhaustion -> Err::pool_exhausted naming the arena.
#pragma once
#include <memory_resource>
#include <optional>
#include <span>
#include <vector>

#include "algo/core/arena.hpp"
#include "algo/core/budget.hpp"
#include "algo/model/arena_resource.hpp"
#include "algo/model/dense.hpp"
#include "algo/model/frame_source.hpp"
#include "algo/model/pair_matcher.hpp"
#include "algo/model/sfm.hpp"
#include "algo/model/tracker.hpp"

namespace magpie::model {

struct ModelConfig {
  Intrinsics K;
  PoseMode poses = PoseMode::none;
  std::vector<Mat3> given_R;  // prior / known poses (x_cam = R X + t), one per frame
  std::vector<Vec3> given_t;
  TrackerParams tracker;
  MatchParams match;
  SfmParams sfm;
  DenseParams dense;
  int match_window = 3;         // sequential frames: descriptor-match each with the next `match_window`
                                // unordered frames (tracker.sequential false): each frame with
                                // its `retrieval_partners` most similar frames (coarse_similarity)
  int retrieval_features = 300;
  int retrieval_partners = 8;
  int retrieval_min = 12;
  double loop_max_deg = 35;     // after SfM: match registered views whose axes differ less
  int loop_max_pairs = 200;
  double dense_min_deg = 4;     // parallax range of a dense pair
  double dense_max_deg = 25;
  int min_features = 60;        // median features per frame below this: no texture
  double min_registered_fraction = 0.5;
  std::size_t max_points = 600000;  // dense point capacity (fixed memory)
  bool dense_enabled = true;
  // Keep only dense points within crop_radius of crop_centre (world frame) when crop is set: a
  // stand-in for the desk-plane segmentation (issue 4 §5), which is not built yet.
  bool crop = false;
  Vec3 crop_centre = Vec3::Zero();
  double crop_radius = 0.15;
};

enum class Stage { track, match, tracks, sfm, loop, refine, dense, done, failed };
constexpr int kStages = 9;
const char* stage_name(Stage s);

struct ModelSummary {
  int frames = 0;
  long features = 0;           // summed over frames
  int median_features = 0;
  int pairs_matched = 0, loop_pairs = 0, matches = 0;
  int tracks = 0;
  int registered = 0;
  int sparse_points = 0;
  double rms_px = 0;
  int dense_pairs = 0;
  long dense_points = 0;
  DenseStats dense;
  double stage_us[kStages] = {};  // measured with the budget's clock (0 when it has none)
  std::size_t arena_high_water = 0, arena_capacity = 0;
};

class ModelJob {
 public:
  ModelJob(const FrameSource& src, Arena& arena, ModelConfig cfg);

  StepState step(const Budget& budget);
  Stage stage() const { return stage_; }
  double progress() const;  // 0..1, rough
  const Error& error() const { return error_; }
  const ModelSummary& summary() const { return sum_; }

  int frames() const { return src_.count(); }
  bool registered(int f) const;
  const BaCamera& camera(int f) const;
  std::span<const pc::OrientedPoint> points() const { return {points_.data(), points_.size()}; }

 private:
  void unit();  // one unit of the current stage; may change stage_ or fail
  void fail(const Error& e);
  void start_match();
  void start_loop();
  void start_dense();
  const Sfm& sfm() const { return sfm2_ ? *sfm2_ : *sfm1_; }

  const FrameSource& src_;
  Arena& arena_;
  ArenaResource mr_;
  ModelConfig cfg_;
  Stage stage_ = Stage::track;
  Error error_;
  ModelSummary sum_;
  Tracker tracker_;
  std::vector<FrameFeatures> features_;
  std::vector<std::pair<int, int>> todo_;  // pairs for match / loop / dense
  std::size_t todo_next_ = 0;
  std::vector<PairMatches> matches_;
  std::vector<std::uint8_t> matched_;      // frames x frames
  std::vector<int> similarity_;            // frames x frames, coarse (unordered sets)
  int retrieve_row_ = -1;                  // next row of similarity_ to fill; -1 = not needed
  std::optional<Tracks> tracks1_, tracks2_;
  std::optional<Sfm> sfm1_, sfm2_;
  std::pmr::vector<pc::OrientedPoint> points_;
};

}  // namespace magpie::model
