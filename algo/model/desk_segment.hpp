// Desk-plane segmentation (issue 4 §5): given where the object stands, fit the desk plane by
// RANSAC to the points around it and keep what stands on the plane near that position (above it
// by more than the plane's noise, within a radius of the position, below a height limit).
//
// Resumable (DeskSegmenter): a pass counting the points near the position, a pass taking the
// RANSAC's even sample of them, the hypotheses a few at a time, the refit, and the crop in
// chunks of points; step() does units until the budget's deadline. Each unit is bounded by
// chunk_points points or chunk_evaluations point-to-plane tests (at 100k points the one-shot
// call took 18-33 ms, far beyond a 3 ms slice). The result is that of the one-shot call.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <optional>
#include <random>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/model/standing_parts.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct DeskSegmentParams {
  double radius = 0.15;        // m, horizontal distance from the object position kept
  double fit_radius = 0.30;    // m, points within this of the position take part in the plane fit
  double plane_tol = 0.002;    // m, inlier distance of the plane RANSAC
  double above_margin = 0.004; // m, kept points stand at least this far above the plane
  double max_height = 0.40;    // m, above the plane
  int iterations = 300;
  int sample = 3000;           // points the RANSAC scores each hypothesis on (spread over all)
  double min_inlier_fraction = 0.05;
  std::uint32_t seed = 1;
  // The desk is below the object: planes passing nearer than this to the object position, or
  // above it, are its own faces, not the desk.
  double min_object_height = 0.01;
  // World up when known (the arm's frame): planes tilted more than max_tilt_deg from it, or
  // with the object below them, are rejected. Zero: unknown (poses from images only).
  Vec3 up = Vec3::Zero();
  double max_tilt_deg = 15;
  // Nothing stands under the desk: a plane with more than max_below x its inliers further than
  // below_margin beneath it is a horizontal slice through the object's own sides (a can's wall
  // holds 5 % of its points in any 4 mm band, as many as a sparsely seen desk), not the desk.
  double below_margin = 0.006;
  double max_below = 0.25;
  int chunk_points = 8192;         // points per counting / sampling / crop unit
  int chunk_evaluations = 49152;   // point-to-plane tests per RANSAC unit (hypotheses x sample)
  // With a plane: of what stands in the crop, only the parts an object can be (standing_parts.hpp);
  // cell_m 0 keeps every part.
  StandingPartsParams parts;
};

struct DeskSegmentStats {
  bool plane_found = false;
  Vec3 normal = Vec3::UnitZ();  // unit, pointing to the object's side
  double offset = 0;            // plane: normal . x + offset = 0
  long plane_inliers = 0, kept = 0, removed = 0;
  StandingPartsStats parts;  // `removed` above includes parts.removed
};

// Removes from `pts` everything that is not on the object; without a plane (too few inliers),
// keeps the points within radius of the position. Cost: iterations x sample + 3 passes over pts.
// `pts` must not change while the segmenter works on it; scratch (the sample) comes from `mr`.
class DeskSegmenter {
 public:
  DeskSegmenter(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p,
                std::pmr::memory_resource* mr = std::pmr::get_default_resource());
  StepState step(const Budget& budget);
  const DeskSegmentStats& stats() const { return st_; }

 private:
  enum class Phase { count, sample, ransac, refit, crop, parts, done };
  void unit();
  void ransac_unit();
  void refit();
  bool off(const pc::OrientedPoint& q) const;

  std::pmr::vector<pc::OrientedPoint>& pts_;
  Vec3 object_;
  DeskSegmentParams p_;
  DeskSegmentStats st_;
  Phase phase_ = Phase::count;
  std::size_t next_ = 0, write_ = 0;  // point cursor; crop: where the next kept point goes
  std::size_t near_ = 0, stride_ = 1; // points within fit_radius; every stride-th is sampled
  std::pmr::memory_resource* mr_;
  std::pmr::vector<Vec3> sample_;
  std::optional<StandingParts> parts_;
  std::mt19937 rng_;
  int iteration_ = 0;
  Vec3 best_n_ = Vec3::UnitZ();
  double best_d_ = 0;
  long best_ = 0;
  bool found_ = false;
  Vec3 foot_obj_ = Vec3::Zero();
};

// The whole segmentation in one call.
DeskSegmentStats segment_on_desk(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p);

}  // namespace magpie::model
