// How much of the object's own surface has texture (issue 4: an object without texture is
// refused with the measured cause, never modelled). After desk segmentation the points left
// stand on the desk at the object. An even sample of them is looked at in each one's most
// frontal kept view (the view whose ray meets its normal most squarely, within max_view_deg):
// a point is textured when the (2h+1)^2 window about its projection varies in two directions,
// the smaller eigenvalue of its structure tensor (mean of the outer products of the central-
// difference gradients) at least min_gradient^2. A straight edge (a silhouette, the crease
// between two faces) varies across itself only, a lit blank face by its shading ramp and the
// camera's noise (on the emulator's plain box the root of that eigenvalue is 1.0-1.2 grey
// levels per pixel). The textured share is a property of the object's surface, not of how
// many views or points there are.
//
// What it separates: the built-in plain box at 60 views kept 2297 points after segmentation
// and expansion, 1862 of them in a sheet 1-4 cm above its top and out past its sides, with the
// box's own grey: corners on its top silhouette (where its edge meets the desk behind)
// triangulated off the surface, and their triangles' plain pixels filled on the word of the
// silhouette's textured ones (DenseParams::vouch_share). The standing-parts pass keeps the
// largest part, the sheet. No count of points refuses it; its points sit on blank face or on
// edges.
//
// Resumable: `chunk` points a unit.
#pragma once
#include <cstddef>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "algo/core/budget.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/expand.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct ObjectTextureParams {
  double min_gradient = 1.5; // grey levels per pixel: root of the structure tensor's smaller eigenvalue
  int half_window = 3;
  double max_view_deg = 80;  // normal vs the ray to the camera
  std::size_t max_points = 4000;  // points looked at (an even sample)
  int chunk = 256;           // points per unit
};

struct ObjectTextureStats {
  long samples = 0, textured = 0;  // points looked at (seen by a view), those textured
  double share() const { return samples > 0 ? static_cast<double>(textured) / static_cast<double>(samples) : 0.0; }
};

class ObjectTexture {
 public:
  // `pts` and `views` must outlive the probe and not change meanwhile.
  ObjectTexture(std::span<const pc::OrientedPoint> pts, std::span<const ExpandView> views, const Intrinsics& K,
                const ObjectTextureParams& p);
  StepState step(const Budget& budget);
  const ObjectTextureStats& stats() const { return st_; }

 private:
  void look(const pc::OrientedPoint& q);

  std::span<const pc::OrientedPoint> pts_;
  std::span<const ExpandView> views_;
  Intrinsics K_;
  ObjectTextureParams p_;
  ObjectTextureStats st_;
  std::size_t next_ = 0, every_ = 1;
  std::vector<Vec3> centres_;  // per view, its camera centre
};

}  // namespace magpie::model
