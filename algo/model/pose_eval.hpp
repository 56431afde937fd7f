// Accuracy of estimated camera poses against ground truth, up to the similarity that SfM
// without metric priors cannot see: a Umeyama fit of the estimated centres onto the true ones,
// then per-view rotation error (angle of R_true * R_est_aligned^T) and centre error, the latter
// as a fraction of the ring radius (mean distance of the true centres from their centroid).
#pragma once
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"

namespace magpie::model {

struct PoseEval {
  int views = 0;                 // views compared (registered in the estimate)
  double median_rot_deg = 0, max_rot_deg = 0;
  double median_centre_pct = 0;  // % of the ring radius
  double max_centre_pct = 0;
  double radius = 0;             // ring radius of the truth [world units]
  double scale = 1;              // of the similarity estimate -> truth
};

// est_R/est_t/true_R/true_t: x_cam = R X + t. `use` marks the views to compare (registered).
Result<PoseEval> evaluate_poses(const std::vector<Mat3>& est_R, const std::vector<Vec3>& est_t,
                                const std::vector<Mat3>& true_R, const std::vector<Vec3>& true_t,
                                const std::vector<bool>& use);

}  // namespace magpie::model
