// KLT tracking over an image stream (paper §3): corners are born in empty image regions
// (minimum-eigenvalue corners, as goodFeaturesToTrack, + cornerSubPix), followed frame to frame by
// pyramidal Lucas-Kanade with a forward-backward check and an epipolar (fundamental-matrix)
// RANSAC against the previous frame, and die when they fail either. Each feature also gets an ORB
// descriptor so that pair_matcher can re-find it across wide baselines.
//
// Tracking one frame is a resumable machine (begin_frame, then step_unit until it says done):
// each unit is bounded by a fixed count of points or pixels (TrackerParams::chunk_points,
// strip_rows) so that a background job can give the tick back within a few ms.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/features.hpp"
#include "algo/model/sift_features.hpp"

namespace magpie::model {

struct TrackerParams {
  int max_features = 2500;
  double quality = 0.003;     // corner quality level (relative to the frame's best corner)
  double min_distance = 6;    // px between corners
  // LK window: the cost goes with its area (the firmware's stream with arm priors uses 11 px:
  // fw::streaming_model_config).
  int klt_window = 21;
  int klt_levels = 3;
  int klt_iterations = 30;    // Lucas-Kanade iterations per level (or until it moves < 0.01 px)
  // Pyramid levels and iterations of the backward (verification) pass, which starts where a
  // good track ends (negative: as the forward pass). Not taken (134 views, arm priors, 11 px):
  // level 0 only tracked the apple 1.2-1.7 s faster and covered it 52.4 -> 55.5 %, the banana
  // 67.9 -> 71.8, the mustard 78.0 -> 80.3, but the built-in can 88.3 -> 87.4 and bottle
  // 94.9 -> 94.5, medians 0.03-0.14 mm worse: it passes more bad tracks (the epipolar test then
  // drops 29 % of the survivors instead of 20 %). With a 0.35 px check: can 87.9, bottle 94.6,
  // apple 0.50 / 1.23 mm. One level: apple 0.51 / 1.22 mm, 52.2 %. Level 0 with 10
  // iterations: soup can 0.66 / 1.30 mm (0.58 / 1.07). Level 0, all ten objects side by side
  // (one run each): job CPU 0.1-1.6 s less on nine (<= 5 s on six instead of two), coverage
  // mustard 78.0 -> 80.3, drill 68.5 -> 71.3, built-in box 83.1 -> 82.8, medians up to 0.14 mm
  // worse (all still inside the targets), but the worst tracking slice ran 12-16 ms late on
  // the mustard bottle in three runs (5-6 ms with the full backward pass): a 3 ms slice must
  // not hold the loop for three control periods. The late units were the per-frame epipolar
  // RANSAC (then one unit, up to 1000 iterations; now in units, epipolar_unit_iterations) fed
  // the extra outliers; capped at 300 iterations
  // no unit passed 6 ms, and side by side on a quiet machine (default -> level 0 + 300): job
  // CPU <= 5 s on 8 -> 9 of 10 (banana 5.44 -> 4.86, apple 5.47 -> 5.27 still over), mustard
  // 78.0 -> 80.2 % (inside the 1.5-point run-to-run spread), medians 0.01-0.14 mm worse on all
  // but the drill (can 0.58 / 0.95 -> 0.70 / 1.15): not taken for one doubtful coverage pass.
  int klt_back_levels = -1;
  int klt_back_iterations = -1;
  double fb_max_px = 0.5;     // forward-backward disagreement that kills a track
  // A frame that is not a keyframe gets new corners only when it lost more than this share of
  // max_features. Most of tracking's CPU goes to corners born where they die at once (on the
  // rendered desk's wood grain 59 % of tracks fail the forward-backward check; a 40 px square
  // whose newborns all died keeps 8 % of the next ones), and a stream loses more than half of
  // its 1500 features in nearly every frame, so at 0.5 every frame is refilled. Not taken
  // (134 views, one run each, same binary, loaded machine, before the object-region births):
  // 1 (refill keyframes only) cut the job's CPU by 33-45 % on all ten objects (banana 7.25 -> 4.49 s, apple 6.97 -> 4.23) with
  // banana 0.73 / 2.37 -> 0.63 / 2.13 mm, soup 0.64 / 1.51 -> 0.58 / 1.16, but built-in box
  // covered 90.6 -> 85.2 %, apple 57.8 -> 54.0 (0.48 / 1.30 -> 0.52 / 1.37 mm), mustard
  // 0.37 -> 0.42 mm, potted meat 0.61 -> 0.65; with 2000 features banana 78.7 %, box still
  // 85.2, potted meat 0.72 / 1.42 mm; with 2500 banana 82.3 %, apple 61.8 % but 0.57 / 1.40 mm,
  // box 85.2. 0.75: banana 75.9 %, apple 0.59 mm; 0.85: apple 54.4 %. With the object-region
  // births (roi_quality) 1 gains coverage instead and the firmware's stream takes it
  // (fw::streaming_model_config).
  // Also measured and dropped: no sub-pixel refinement of a non-keyframe's newborns (banana
  // 0.65 / 2.15 mm 74.4 %, apple 0.57 / 1.50 mm); births capped at 2 in such dead squares
  // (banana covered 66.0 %); each track's LK started where its last motion would take it
  // (constant image velocity; no fewer failures: the failing tracks are the newborn ones), or
  // newborns where their square's tracks moved (15 % fewer failures, banana covered 67.4 %).
  double nonkey_birth_lost = 0.5;
  double epipolar_px = 1.5;   // RANSAC threshold against the previous frame
  int epipolar_sample = 384;  // the RANSAC sees at most this many tracks (spread over all); all are then classified
  // The RANSAC runs in units of at most epipolar_unit_iterations hypotheses (EpipolarRansac),
  // until the usual 0.999 confidence bound or epipolar_iterations in all. One 1000-hypothesis
  // unit (the default: one call, as before) held a slice 12-24 ms when many tracks were bad
  // (level-0 backward pass; refilling keyframes only); 200 a unit kept those runs at 5.1 ms
  // (apple, was 24.7) and 2.2 ms (mustard, was 12.0). Not the default: 134 views after the
  // object-region births, 200 gives the same models on nine of ten objects, but the mustard
  // bottle 0.41 / 1.04 -> 0.42 / 1.11 mm, 85.2 -> 85.0 % (before them 0.37 / 1.17 -> 0.34 /
  // 1.18, 84.1 -> 86.2): a bound to take together with what feeds the RANSAC more outliers.
  // The firmware stream, which now refills keyframes only, takes 200 (fw::streaming_model_config).
  int epipolar_unit_iterations = 1000;
  int epipolar_iterations = 1000;
  // true: frames are a stream (the arm's capture) and KLT follows features from one frame to
  // the next. false: an unordered set (Middlebury files are not in ring order): every frame
  // detects its own corners and only descriptor matches link them.
  bool sequential = true;
  // rootsift (unordered sets only): SIFT keypoints with RootSIFT descriptors instead of corners
  // + ORB, for views too far apart for ORB. One frame is one unit (not bounded like the rest):
  // an offline choice for small wide-baseline sets, not the firmware's stream.
  Descriptor descriptor = Descriptor::orb;
  SiftParams sift;
  // Births where the object is (0: off). A frame may come with the object's image region (a
  // disc: Tracker::begin_frame); corners inside it above roi_quality x the frame's best corner
  // are born before any outside it (those keep `quality`). The lit desk and room hold most of a
  // view's strong corners, and the shaded, faintly textured lower side of a round object lost
  // nearly every birth to them (apple, 134 views: 5 of 1500 features a frame on its lower fifth).
  double roi_quality = 0;
  int subpix_iterations = 20; // cornerSubPix iterations of a new corner (or until it moves < subpix_eps px)
  double subpix_eps = 0.01;
  int chunk_points = 96;      // points per LK / sub-pixel / ORB unit
  int strip_rows = 40;        // image rows per corner-response unit
};

// What the last unit did, for the bound tests and the bench.
struct UnitWork {
  int points = 0;  // features handled (LK, sub-pixel, ORB, RANSAC sample)
  long pixels = 0; // pixels handled (pyramid, corner response)
};

// Fundamental-matrix RANSAC (OpenCV's 7-point FM_RANSAC) over fixed correspondences, resumable:
// each step() runs at most unit_iterations hypotheses, the first on the points in the order
// given (so a set that converges within one unit gets what one whole call would give), each
// later one on a fresh seeded shuffle (OpenCV's RANSAC draws the same hypotheses for the same
// input). The model with the most inliers (error epipolar_error2 <= px^2 over all points) is
// kept; it is done when its inlier share makes the iterations so far reach 0.999 confidence for
// 7-point samples, or after max_iterations.
class EpipolarRansac {
 public:
  void start(std::vector<cv::Point2f> a, std::vector<cv::Point2f> b, double px, int unit_iterations, int max_iterations);
  bool step();  // true when done (also when there are fewer than 8 points)
  bool has_model() const { return best_ >= 0; }
  const cv::Matx33d& model() const { return F_; }
  int inliers() const { return best_; }
  int units() const { return units_; }
  long iterations() const { return iterations_; }

 private:
  std::vector<cv::Point2f> a_, b_, sa_, sb_;
  std::vector<std::size_t> order_;
  double px_ = 1.5;
  int unit_ = 200, max_ = 1000, units_ = 0, best_ = -1;
  long iterations_ = 0;
  cv::Matx33d F_;
};

class Tracker {
 public:
  Tracker(const TrackerParams& p, const Intrinsics& K) : p_(p), K_(K) {}

  // Starts tracking `gray` (kept by reference until the frame is done) into `out`. A frame
  // that is not a `keyframe` gets no descriptors (has_desc all 0, desc empty) and, unless it
  // lost more than half of max_features, no new corners: a stream matches by descriptor and
  // adjusts only its keyframes, and KLT carries the corners through the frames between them.
  // `roi` (x, y, radius in pixels; radius <= 0: none) is where the object is (roi_quality).
  Status begin_frame(const cv::Mat& gray, FrameFeatures& out, bool keyframe = true, cv::Vec3f roi = {});
  // Which kind of unit comes next (0..kPhases-1): units of one kind cost about the same, which
  // the modeling job's slice guard relies on.
  static constexpr int kPhases = 12;
  int phase_index() const { return static_cast<int>(phase_); }
  // One bounded unit; true when the frame is complete (features in `out`).
  Result<bool> step_unit();
  bool in_frame() const { return phase_ != Phase::idle; }
  const UnitWork& last_work() const { return work_; }

  // The whole frame in one call (tests, tools).
  Status add_frame(const cv::Mat& gray, FrameFeatures& out);

  int frames() const { return frames_; }
  int tracked_last() const { return tracked_last_; }  // features carried over into the last frame

 private:
  enum class Phase { idle, sift, pyramid, derivatives, lk_forward, lk_backward, epipolar, response, candidates, select, subpix, describe };
  void unit();  // may throw cv::Exception
  Result<bool> sift_unit();
  void start_births();
  bool in_roi(int x, int y) const;
  void rank_roi_first();
  void start_tracking();
  bool pyramid_level_unit();  // false when every level is built
  bool derivative_strip_unit();
  static void zero_derivative_border(const cv::Mat& der, int r0, int r1);
  void finish();

  TrackerParams p_;
  Intrinsics K_;
  Phase phase_ = Phase::idle;
  UnitWork work_;
  cv::Mat gray_;
  FrameFeatures* out_ = nullptr;
  bool keyframe_ = true;
  std::size_t cursor_ = 0;
  int level_ = 0, level_row_ = 0;     // pyramid level and row being built
  std::vector<cv::Mat> pyr_, prev_pyr_;
  std::vector<cv::Point2f> prev_px_, fwd_, back_;
  std::vector<std::uint8_t> st1_, st2_;
  std::vector<std::size_t> back_idx_;  // features the backward pass checks (forward kept them inside the frame)
  std::vector<std::int32_t> prev_chain_;
  std::vector<cv::Point2f> px_;       // this frame's features so far (tracked, then born)
  std::vector<std::int32_t> chain_;
  std::vector<cv::Point2f> cand_a_, cand_b_;  // tracks that passed forward-backward
  std::vector<std::int32_t> cand_id_;
  EpipolarRansac ransac_;
  bool ransac_started_ = false;
  cv::Mat eig_;                        // corner response of the frame
  float eig_max_ = 0;
  cv::Vec3f roi_;                      // the frame's object region (roi_quality)
  struct Corner { float v; int x, y; };
  std::vector<Corner> corners_;
  std::size_t born_begin_ = 0;
  int want_ = 0;
  std::int32_t next_chain_ = 0;
  int frames_ = 0;
  int tracked_last_ = 0;
};

// ORB descriptors at given positions (orientation from the intensity centroid, as ORB does),
// for features [begin, end) of f; f.desc / f.has_desc must already be sized to f.size().
void describe_range(const cv::Mat& gray, FrameFeatures& f, int begin, int end);
void describe(const cv::Mat& gray, FrameFeatures& f);

}  // namespace magpie::model
