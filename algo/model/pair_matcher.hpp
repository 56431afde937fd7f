// Wide-baseline correspondences between two frames: ORB (Hamming) or RootSIFT (Euclidean)
// descriptor matching (Lowe ratio test, mutual best) verified by a fundamental-matrix RANSAC.
// Used for view pairs that KLT cannot bridge (sparse rings) and to close the loop.
#pragma once
#include <algorithm>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/features.hpp"

namespace magpie::model {

struct MatchParams {
  float ratio = 0.8f;
  float sift_ratio = 0.8f;      // Lowe's ratio on RootSIFT distances
  int max_hamming = 64;
  double epipolar_px = 1.5;
  int min_inliers = 20;
  int min_putative = 30;       // fewer ratio-test survivors: not the same scene part, skip RANSAC
  int ransac_iterations = 2000;
  bool guided = false;          // after the RANSAC, re-match along epipolar lines
  float guided_ratio = 0.8f;
  int guided_max_hamming = 64; // true pairs have high inlier ratios; this bounds the cost of false ones
  // Features of the two frames that one KLT chain already links are left out of the matching
  // (their match would join nothing): a stream's keyframe matched with the previous ones then
  // compares only the corners KLT lost or gained between them. Frames of an unordered set
  // share no chains, so they are matched whole.
  bool skip_shared_chains = true;
  int chunk_rows = 192;         // descriptors of frame a per matching unit (each against all of b)
  int ransac_sample = 512;      // each RANSAC unit sees at most this many putative matches (a fresh shuffle each unit)
  int ransac_unit_iterations = 200;  // hypotheses per unit; units repeat until confident or ransac_iterations
  // Units run even when the first looks confident. One is enough with USAC's local
  // optimisation and the LS refit after it (templeRing: 3 plain-RANSAC units 0.139 deg, 5.8 s of
  // matching; 1 USAC unit 0.156 deg, 2.2-3.4 s).
  int ransac_min_units = 1;
  int ransac_method = 35;       // cv::USAC_FAST (checked in pair_matcher.cpp); cv::FM_RANSAC (8) also works
};

// Squared distance of b to the epipolar line of a and of a to that of b (b^T F a = 0), the
// larger one: the error OpenCV's fundamental-matrix RANSAC thresholds.
inline double epipolar_error2(const cv::Matx33d& F, cv::Point2f a, cv::Point2f b) {
  const cv::Vec3d l2 = F * cv::Vec3d(a.x, a.y, 1), l1 = F.t() * cv::Vec3d(b.x, b.y, 1);
  const double d2 = l2[0] * b.x + l2[1] * b.y + l2[2], d1 = l1[0] * a.x + l1[1] * a.y + l1[2];
  return std::max(d1 * d1 / std::max(1e-30, l1[0] * l1[0] + l1[1] * l1[1]),
                  d2 * d2 / std::max(1e-30, l2[0] * l2[0] + l2[1] * l2[1]));
}

struct PairMatches {
  int a = -1, b = -1;                      // frame indices
  std::vector<std::pair<int, int>> feats;  // (feature in a, feature in b), verified
  int putative = 0;                        // before the RANSAC
};

// Cheap view-similarity for choosing which pairs to match in an unordered set: mutual
// ratio-test matches among the `strongest` first (best-scored) features of each frame.
int coarse_similarity(const FrameFeatures& fa, const FrameFeatures& fb, int strongest, const MatchParams& p);

// Matching one pair as a resumable machine: each step_unit() matches at most chunk_rows
// descriptors of a against b, or runs the RANSAC on at most ransac_sample matches, so a
// background job can give the tick back within a few ms. Frames' features must stay alive and
// unchanged until done.
class PairMatchJob {
 public:
  PairMatchJob(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb, const MatchParams& p);
  Result<bool> step_unit();  // true when done; then take()
  PairMatches take() { return std::move(out_); }
  long last_work() const { return work_; }  // descriptor comparisons (or RANSAC points) of the last unit
  // Which kind of unit comes next (0..kPhases-1): units of one kind cost about the same, which
  // the modeling job's slice guard relies on.
  static constexpr int kPhases = 5;
  int phase_index() const { return static_cast<int>(phase_); }

 private:
  enum class Phase { index, rows, ransac, guided, done };
  void unit();
  void collect_mutual(std::vector<std::pair<int, int>>& out) const;
  void start_rows(bool guided);

  const FrameFeatures& fa_;
  const FrameFeatures& fb_;
  MatchParams p_;
  Phase phase_ = Phase::index;
  PairMatches out_;
  long work_ = 0;
  std::vector<int> ia_, ib_;
  std::vector<float> fa_float_, fb_float_;  // RootSIFT as unit floats, in ia_ / ib_ order
  std::size_t row_ = 0;
  bool guided_ = false;
  double F_[9] = {};
  std::vector<std::uint64_t> b_words_;      // b's ORB descriptors in ib_ order (unguided rows)
  std::vector<int> col_best_, col_arg_, row_arg_;
  std::vector<std::uint8_t> row_ok_;
  std::vector<std::pair<int, int>> cand_;
  int ransac_units_ = 0, best_inliers_ = -1;
  double best_F_[9] = {};
  void finish_ransac();
};

// The whole pair in one call.
Result<PairMatches> match_pair(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb,
                               const Intrinsics& K, const MatchParams& p);

}  // namespace magpie::model
