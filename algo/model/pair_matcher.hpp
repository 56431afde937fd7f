// Wide-baseline correspondences between two frames: ORB descriptor matching (Lowe ratio test,
// mutual best) verified by a fundamental-matrix RANSAC.
// Used for view pairs that KLT cannot bridge (sparse rings) and to close the loop.
#pragma once
#include <utility>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/features.hpp"

namespace magpie::model {

struct MatchParams {
  float ratio = 0.8f;
  int max_hamming = 64;
  double epipolar_px = 1.5;
  int min_inliers = 20;
  int min_putative = 30;       // fewer ratio-test survivors: not the same scene part, skip RANSAC
  int ransac_iterations = 2000;
  bool guided = false;          // after the RANSAC, re-match along epipolar lines
  float guided_ratio = 0.8f;
  int guided_max_hamming = 64; // true pairs have high inlier ratios; this bounds the cost of false ones
};

struct PairMatches {
  int a = -1, b = -1;                      // frame indices
  std::vector<std::pair<int, int>> feats;  // (feature in a, feature in b), verified
  int putative = 0;                        // before the RANSAC
};

// Cheap view-similarity for choosing which pairs to match in an unordered set: mutual
// ratio-test matches among the `strongest` first (best-scored) features of each frame.
int coarse_similarity(const FrameFeatures& fa, const FrameFeatures& fb, int strongest, const MatchParams& p);

Result<PairMatches> match_pair(int a, const FrameFeatures& fa, int b, const FrameFeatures& fb,
                               const Intrinsics& K, const MatchParams& p);

}  // namespace magpie::model
