// KLT tracking over an image stream (paper §3): corners are born in empty image regions
// (goodFeaturesToTrack + cornerSubPix), followed frame to frame by pyramidal Lucas-Kanade with a
// forward-backward check and an epipolar (fundamental-matrix) RANSAC against the previous frame, and die
// when they fail either. Each feature also gets an ORB descriptor so that pair_matcher can
// re-find it across wide baselines.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/features.hpp"

namespace magpie::model {

struct TrackerParams {
  int max_features = 2500;
  double quality = 0.003;     // goodFeaturesToTrack quality level (relative to the best corner)
  double min_distance = 6;    // px between corners
  int klt_window = 21;
  int klt_levels = 3;
  double fb_max_px = 0.5;     // forward-backward disagreement that kills a track
  double epipolar_px = 1.5;   // RANSAC threshold against the previous frame
  // true: frames are a stream (the arm's capture) and KLT follows features from one frame to
  // the next. false: an unordered set (Middlebury files are not in ring order): every frame
  // detects its own corners and only descriptor matches link them.
  bool sequential = true;
};

class Tracker {
 public:
  Tracker(const TrackerParams& p, const Intrinsics& K) : p_(p), K_(K) {}

  // Tracks into `gray` from the previous frame, births new corners, describes them all.
  Status add_frame(const cv::Mat& gray, FrameFeatures& out);

  int frames() const { return frames_; }
  int tracked_last() const { return tracked_last_; }  // features carried over into the last frame

 private:
  TrackerParams p_;
  Intrinsics K_;
  std::vector<cv::Mat> prev_pyr_;
  std::vector<cv::Point2f> prev_px_;
  std::vector<std::int32_t> prev_chain_;
  std::int32_t next_chain_ = 0;
  int frames_ = 0;
  int tracked_last_ = 0;
};

// ORB descriptors at given positions (orientation from the intensity centroid, as ORB does).
void describe(const cv::Mat& gray, FrameFeatures& f);

}  // namespace magpie::model
