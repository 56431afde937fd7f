// The whole modeling pipeline as one resumable job: step(budget) does units of work (one
// frame tracked, one pair matched, one view registered, one dense pair) until the budget's
// deadline, then returns; the next call resumes. The same object serves the CLI (one long
// budget, progress bar between slices) and the firmware's background task.
//
// Stages: track (KLT + ORB per frame) -> match (descriptor matches within a window of
// following frames) -> tracks (union-find) -> sfm (incremental, or from given poses) ->
// loop (match registered views that the poses say look at the same side but were never
// matched; then re-triangulate and adjust again) -> dense (close pairs) -> done.
// A stream with arm priors (the firmware's capture) picks its loop pairs from those poses and
// matches them while it tracks, so after the capture only the tracks, one SfM pass (its
// keyframes adjusted with the arm's priors, the frames between them placed on the points) and
// the dense pairs remain.
//
// Memory: every container the job keeps is drawn from the given Arena (the board's modeling
// arena); OpenCV's internal temporaries (pyramids, matcher buffers) and the two frames of the
// pair in hand are outside it. Exhaustion -> Err::pool_exhausted naming the arena.
#pragma once
#include <array>
#include <memory_resource>
#include <optional>
#include <span>
#include <vector>

#include "algo/core/arena.hpp"
#include "algo/core/budget.hpp"
#include "algo/model/arena_resource.hpp"
#include "algo/model/dense.hpp"
#include "algo/model/desk_segment.hpp"
#include "algo/model/expand.hpp"
#include "algo/model/frame_source.hpp"
#include "algo/model/normal_pass.hpp"
#include "algo/model/object_texture.hpp"
#include "algo/model/pair_matcher.hpp"
#include "algo/model/point_refine.hpp"
#include "algo/model/sfm.hpp"
#include "algo/model/tracker.hpp"
#include "algo/model/visibility_filter.hpp"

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
  PointRefineParams refine;  // after merging (and segmentation): normals by local fit, isolated points out
  // With crop, after the refit: the model grows from its points into the surface the kept views
  // see but no dense triangle filled (expand.hpp).
  ExpandParams expand;
  // With crop, after the expansion: points that the kept views see inside the surface the
  // others make (or floating in front of it) leave the model (visibility_filter.hpp).
  VisibilityParams visibility;
  // With crop, last: every normal fitted again over the finished model (normal_pass.hpp).
  NormalPassParams normals;
  int match_window = 3;         // sequential frames: descriptor-match each with the next `match_window`
                                // unordered frames (tracker.sequential false): each frame with
                                // its `retrieval_partners` most similar frames (coarse_similarity)
  // Unordered sets of at most this many frames are taken as wide-baseline (a sparse ring of views
  // far apart): RootSIFT features, and every pair matched (a few hundred pairs at most).
  int wide_max_frames = 24;
  int retrieval_features = 300;
  int retrieval_partners = 8;
  int retrieval_min = 12;
  double loop_max_deg = 35;     // after SfM: match registered views whose axes differ less
  int loop_max_pairs = 200;
  // Sequential frames with arm priors: the loop pairs are chosen from the prior poses as each
  // frame is tracked and matched during the capture (up to this many earlier keyframes per
  // keyframe, axes nearest first, beyond the match window), and SfM then runs once on the
  // tracks they make (no second pass). Known poses keep the loop stage after SfM.
  int loop_per_frame = 3;
  // Streams whose source keeps only some frames for the dense stage (FrameSource::keeps):
  // only those frames get descriptors (keyframes: the match window and the loop pairs are
  // among them) and only they are bundle-adjusted; the rest are linked by KLT and placed on
  // the points at the end (Sfm::set_adjusted).
  bool keyframes_only = true;
  // With keyframes_only: the keyframes are every keyframe_every-th frame instead of the frames
  // the source keeps (0), so the frames kept for the dense stage need not be the keyframes.
  // Not taken (firmware stream, 134 views, seed 1, bench_model_rendered, BENCH_KEYFRAME_EVERY):
  // every 3rd frame kept for the dense stage is a keyframe now, and 3 gives the same models. Dense
  // frames every 2nd with keyframes every 3rd: apple 76.7 -> 69.0 % covered, drill 73.3 -> 73.5
  // (the dense pairs of frames that are no keyframes have few corners with points). Keyframes
  // every 2nd, dense frames every 3rd: cracker box 0.60 -> 1.17 mm median, the same kept frames'
  // median centre error 1.06 -> 1.51 mm against the same priors, apple 66.9 %, drill 74.4;
  // every 6th: cracker box 1.60 mm (centre 1.88 mm), 86.2 %.
  int keyframe_every = 0;
  double dense_min_deg = 4;     // parallax range of a dense pair
  double dense_max_deg = 25;
  int dense_partners = 1;       // dense pairs per view: its best partners by shared points
  // Corners of a dense pair's triangles also from points seen in its first view only (their
  // projection in the second; the fill's NCC search and plane test and the refit's plane
  // judge what they give). On lower sides and sides seen at 45-65 degrees the tracks end
  // before the partner view. Firmware stream, 134 views: coverage cracker box 78.0 -> 83.6 %,
  // banana 51 -> 66, built-in box 72.8 -> 75.8, can 83.2 -> 86.9; median distance to the true
  // surface unchanged within 0.02 mm on all 10 objects (bench_model_rendered).
  bool dense_project_corners = true;
  int min_features = 60;        // median features per frame below this: no texture
  double min_registered_fraction = 0.5;
  std::size_t max_points = 600000;  // dense point capacity (fixed memory)
  bool dense_enabled = true;
  // With crop set: fit the desk plane around crop_centre (world frame) and keep the dense points
  // standing on it within crop_radius (desk_segment.hpp); without a plane, the radius crop.
  bool crop = false;
  DeskSegmentParams segment;
  // With crop and pose priors: the tracker's births favour the object's image region, the disc
  // of this radius about crop_centre seen from the frame's prior pose (TrackerParams::
  // roi_quality; 0: no region).
  double birth_roi_m = 0;
  Vec3 crop_centre = Vec3::Zero();
  double crop_radius = 0.15;
  // With crop: fewer model points than this left on the object (standing on the desk within
  // the crop) is no texture. The frame-level feature count cannot see it: an untextured object
  // on a textured desk has plenty of features per frame, all on the desk and the room, and its
  // dense points are the desk's (segmented away) plus a few along its silhouette. A textured
  // object gives tens of thousands (cracker box, 60 views: > 20000).
  // Optional need per dense pair (the silhouette points grow with the pairs). Off: the plain box
  // at 24 views keeps 215 per pair, but the textured banana only 77 and the apple 228 (45 pairs
  // at 134 views), so a per-pair need refused real objects; a small object is no plain one.
  long min_object_points = 2000;
  long min_object_points_per_pair = 0;
  // With crop: the textured share of the object's own image region (object_texture.hpp) below
  // this is no texture, whatever the points; 0: not measured.
  double min_texture_share = 0;
  ObjectTextureParams texture;
  // Frames arriving while the job runs (the firmware's capture): the source grows, frames are
  // tracked (and, when sequential, matched to their predecessors) as they come, and the job
  // goes on past tracking only after end_capture(). max_frames bounds the source's growth.
  bool streaming = false;
  int max_frames = 0;
  // step() begins no unit (after the slice's first) that the time left cannot hold by what
  // units of its kind cost lately. 134 rendered views, 3 ms slices, thread CPU, the ten
  // objects of bench_model_rendered: slices more than 0.45 ms late (the tick's room beyond the
  // task table) while frames come 941 -> 23 (mustard 125 -> 4), 987 -> 63 in all; the same
  // models point for point; 13-32 % more slices (the waste at the end of a slice the guard closes early).
  bool slice_guard = true;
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
  // Worst lateness of a step() return past its deadline, and the stage it happened in: the
  // background slot's contract is to give the tick back within a few ms.
  double max_late_us = 0;
  Stage max_late_stage = Stage::track;
  // Largest single unit of tracking and matching, in deterministic work counts (the bound a
  // slice's lateness follows from): features per LK / sub-pixel / ORB / RANSAC unit, pixels
  // per pyramid / corner-response / ORB-crop unit, descriptor comparisons per matching unit.
  int max_unit_points = 0;
  long max_unit_pixels = 0;
  long max_unit_compares = 0;
  // Units the slice guard left for the next slice (step()): their kind's recent cost would have
  // run the slice past its deadline.
  long deferred_units = 0;
  std::size_t arena_high_water = 0, arena_capacity = 0;
  DeskSegmentStats segment;  // when cfg.crop
  ObjectTextureStats texture;  // when cfg.crop and min_texture_share > 0
  PointRefineStats refine;
  ExpandStats expand;
  PointRefineStats refine_after_expand;  // ExpandParams::refine_after
  VisibilityStats visibility;
  NormalPassStats normals;
};

class ModelJob {
 public:
  ModelJob(const FrameSource& src, Arena& arena, ModelConfig cfg);

  StepState step(const Budget& budget);
  // Streaming (cfg.streaming): the pose prior of the frame just added to the source, and the
  // end of the capture. Poses must come in frame order, one per frame.
  Status add_pose(const Mat3& R, const Vec3& t);
  void end_capture() { capture_open_ = false; }
  bool capture_open() const { return capture_open_; }
  bool waiting() const { return waiting_; }  // last step() ran out of frames, not of time
  Stage stage() const { return stage_; }
  double progress() const;  // 0..1, rough
  const Error& error() const { return error_; }
  const ModelSummary& summary() const { return sum_; }

  int frames() const { return src_.count(); }
  bool registered(int f) const;
  const BaCamera& camera(int f) const;
  std::span<const pc::OrientedPoint> points() const { return {points_.data(), points_.size()}; }
  // Diagnostics (the bench's coverage diagnosis): the features of a tracked frame (nullptr
  // before it is tracked), and the structure from motion once it has run (nullptr before).
  const FrameFeatures* frame_features(int f) const {
    return f >= 0 && static_cast<std::size_t>(f) < features_.size() ? &features_[static_cast<std::size_t>(f)] : nullptr;
  }
  const Sfm* structure() const { return sfm2_ ? &*sfm2_ : sfm1_ ? &*sfm1_ : nullptr; }

 private:
  void unit(const Budget& budget);  // one unit of the current stage; may change stage_ or fail
  // The kind of the unit unit() would run next, for the slice guard; -1 for a unit handed the
  // budget (SfM, dense filling, refinement, segmentation), which keeps its own deadline.
  int unit_kind() const;
  static constexpr int kUnitKinds = kStages + PairMatchJob::kPhases + 1 + Tracker::kPhases;
  double expected_cost_us(int kind) const;  // a kind not seen yet: the dearest so far
  void track_unit();
  bool match_unit();                // one unit of the pair in hand or of the next queued pair; false: none left
  void finish_tracking();
  void begin_dense_pair();
  std::size_t cell(int a, int b) const { return static_cast<std::size_t>(a * cap_ + b); }
  void fail(const Error& e);
  void start_match();
  void start_loop();
  void start_dense();
  bool keyframe(int f) const {
    if (!cfg_.keyframes_only || !cfg_.tracker.sequential) return true;
    return cfg_.keyframe_every > 0 ? f % cfg_.keyframe_every == 0 : src_.keeps(f);
  }
  bool loop_from_given() const { return cfg_.poses == PoseMode::prior && cfg_.tracker.sequential; }
  void queue_pairs_of(int f);
  cv::Vec3f birth_roi(int f) const;
  const Sfm& sfm() const { return sfm2_ ? *sfm2_ : *sfm1_; }

  const FrameSource& src_;
  Arena& arena_;
  ArenaResource mr_;
  ModelConfig cfg_;
  Stage stage_ = Stage::track;
  Error error_;
  ModelSummary sum_;
  Tracker tracker_;
  // What a unit of each kind has cost lately (the budget's clock, us): the largest recent
  // cost, decaying an eighth of the way to each cheaper one; negative before its first unit.
  std::array<double, kUnitKinds> unit_cost_us_{};
  double dearest_unit_us_ = 0;  // the largest of them so far
  std::vector<FrameFeatures> features_;
  std::vector<std::pair<int, int>> todo_;  // pairs for match / loop / dense
  std::vector<int> keyframes_;             // tracked frames with descriptors, in order
  std::size_t todo_next_ = 0;
  std::vector<PairMatches> matches_;
  std::vector<std::uint8_t> matched_;      // frames x frames
  std::vector<int> similarity_;            // frames x frames, coarse (unordered sets)
  int retrieve_row_ = -1;                  // next row of similarity_ to fill; -1 = not needed
  std::optional<Tracks> tracks1_, tracks2_;
  std::optional<TrackBuilder> builder_;    // the tracks being built (a unit at a time)
  std::optional<Sfm> sfm1_, sfm2_;
  std::pmr::vector<pc::OrientedPoint> points_;
  int cap_ = 0;                 // frames the pair tables are sized for
  bool capture_open_ = false;
  bool waiting_ = false;
  // The dense pair in hand (its frames and correspondences are outside the arena).
  std::optional<Frame> dense_a_, dense_b_;
  std::optional<DensePairInput> dense_in_;
  std::optional<DensePair> dense_pair_;
  std::optional<DeskSegmenter> segmenter_;
  std::optional<ObjectTexture> texture_probe_;
  bool texture_checked_ = false;
  void load_kept_views();
  std::optional<PointRefiner> refiner_;
  std::pmr::vector<ExpandView> expand_views_;
  std::pmr::vector<float> seed_offsets_;
  std::optional<PatchExpander> expander_;
  void start_expand();
  bool expanded_ = false;
  std::optional<NormalPass> normal_pass_;
  std::pmr::vector<BaCamera> visibility_cams_;
  std::optional<VisibilityFilter> visibility_;
  void finish_model();  // the visibility filter, if any, then the normal pass, if any, else done
  void start_normal_pass();
  // The frame being tracked and the pair being matched (their units resume across steps).
  std::optional<Frame> track_frame_;
  std::optional<PairMatchJob> match_job_;
};

}  // namespace magpie::model
