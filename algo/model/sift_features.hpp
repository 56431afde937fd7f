// SIFT keypoints with RootSIFT descriptors (Arandjelovic & Zisserman 2012: the square root of
// the L1-normalised SIFT histogram, so that Euclidean distance compares like the Hellinger
// kernel) for wide-baseline sets: ORB on KLT corners does not survive the ~22 degree steps of a
// sparse ring on matte stone, SIFT's scale-space blobs and gradient histograms do.
//
// Descriptors are stored quantized to one byte per component (x 512, as COLMAP does) to keep
// the modeling arena small; matching dequantizes them to unit float vectors.
#pragma once
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "algo/core/result.hpp"
#include "algo/model/features.hpp"

namespace magpie::model {

struct SiftParams {
  int max_features = 3000;   // strongest kept (OpenCV's nfeatures)
  double contrast = 0.02;    // DoG peak threshold (OpenCV units; COLMAP's default 0.0067 x 3 layers)
  double edge = 10;          // principal-curvature ratio (Lowe)
};

// Detects and describes `gray` into `out` (px, desc, has_desc; kind = rootsift). Keypoints at
// the same pixel (SIFT repeats a point for each dominant orientation) keep only the strongest,
// so that one corner never forms two observations of a track in one frame. chain is left to
// the caller.
Status detect_rootsift(const cv::Mat& gray, const SiftParams& p, FrameFeatures& out);

// Unit float vectors (128 per feature) of the features listed in `index`, row after row.
void rootsift_floats(const FrameFeatures& f, const std::vector<int>& index, std::vector<float>& out);

// Rows [i0, i1) of the distance table between A (rows of 128 floats) and all of B: each row keeps
// its best and second best (ratio test on distances), each column its best over all rows so
// far (mutual check once all rows are done). Distances are kept squared, scaled to ints
// (kSiftDistScale), in col_best. Returns the descriptor comparisons made.
constexpr double kSiftDistScale = 1e8;
long rootsift_row_range(const std::vector<float>& A, const std::vector<float>& B, float ratio, std::size_t i0,
                        std::size_t i1, std::vector<int>& col_best, std::vector<int>& col_arg, std::vector<int>& row_arg,
                        std::vector<std::uint8_t>& row_ok);

}  // namespace magpie::model
