// Desk-plane segmentation (issue 4 §5): given where the object stands, fit the desk plane by
// RANSAC to the points around it and keep what stands on the plane near that position (above it
// by more than the plane's noise, within a radius of the position, below a height limit).
#pragma once
#include <cstdint>
#include <memory_resource>
#include <vector>

#include "algo/core/geometry.hpp"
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
};

struct DeskSegmentStats {
  bool plane_found = false;
  Vec3 normal = Vec3::UnitZ();  // unit, pointing to the object's side
  double offset = 0;            // plane: normal . x + offset = 0
  long plane_inliers = 0, kept = 0, removed = 0;
};

// Removes from `pts` everything that is not on the object; without a plane (too few inliers),
// keeps the points within radius of the position. Cost: iterations x sample + 2 passes over pts.
DeskSegmentStats segment_on_desk(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p);

}  // namespace magpie::model
