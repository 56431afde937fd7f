// Visibility consistency over the finished model (as multi-view stereo's depth-map fusion
// judges a point against the depth each view sees there): every view taken renders the model's
// points that face it into a coarse depth buffer, each point a small disc of cells at its
// depth, and keeps per cell the count and the sum of the depths splatted there and the two
// nearest. Then each point is looked at in the views whose rays meet its normal within
// max_view_deg, at its own cell, against the mean depth of the splats there (its own among
// them):
//  - hidden: deeper than hidden_m behind the cell's second nearest splat (another part of the
//    object lies between it and the view, which cannot see it): not tested there;
//  - behind: more than tol_m deeper than the mean (the surface the view sees lies in front:
//    the point is inside the object);
//  - in front: more than tol_m nearer than the mean (it floats in the space the view sees
//    through to the surface);
//  - consistent otherwise, or too few splats in the cell to say.
// A point that at least min_bad views see behind or in front, more than bad_share of the views
// that test it, leaves the model. On the banana at 60 views most points over 3 mm off the true
// surface lay inside it (1007 of 1654), matched a few mm behind the surface the other pairs
// found; most of the others lay a few mm in front of it.
//
// Work: the points times the views taken, at most max_point_views (the views taken evenly
// from the list beyond that). Resumable: step() clears a view's buffer, splats the points and
// then tests them, in chunks, view after view, then drops the judged points in chunks, until
// the budget's deadline. Memory (from `mr`): the buffer (four floats a cell of cell_px pixels
// square) and eleven bytes a point (each point's cell and depth in the view in hand, three
// counts that saturate at 255).
#pragma once
#include <cstdint>
#include <memory_resource>
#include <span>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/features.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct VisibilityParams {
  bool enabled = false;
  int cell_px = 4;             // depth-buffer cell edge in pixels
  double splat_m = 0.0015;     // a point's splat: the cells whose centres lie within this of it (its own at least)
  double max_view_deg = 70;    // views testing a point: the ray to the camera within this of its normal
  double tol_m = 0.003;        // off the cell's mean depth by more than this: behind or in front
  double hidden_m = 0.012;     // deeper than this behind the second nearest splat: hidden (0: never)
  int min_splats = 3;          // fewer splats in the cell (its own included): consistent
  int min_bad = 2;             // views that see the point behind or in front, at least
  double bad_share = 0.5;      // and more than this share of the views that test it
  long max_point_views = 0;    // 0: every view
  int chunk = 4096;            // points or cells between deadline checks
};

struct VisibilityStats {
  long points = 0, views = 0, tests = 0;  // views taken; tests: point-view pairs judged
  long dropped = 0, dropped_behind = 0;   // dropped_behind: more views saw it behind than in front
  double us = 0;                          // by the budget's clock (0 without one)
};

class VisibilityFilter {
 public:
  VisibilityFilter(std::pmr::vector<pc::OrientedPoint>& pts, std::span<const BaCamera> views, const Intrinsics& K,
                   int width, int height, const VisibilityParams& p, std::pmr::memory_resource* mr);
  StepState step(const Budget& budget);
  const VisibilityStats& stats() const { return st_; }

 private:
  enum class Phase { clear, splat, test, compact, done };
  void unit();
  void begin_view();
  bool bad(std::size_t i) const;

  std::pmr::vector<pc::OrientedPoint>& pts_;
  std::span<const BaCamera> views_;
  Intrinsics K_;
  VisibilityParams p_;
  VisibilityStats st_;
  int gw_ = 0, gh_ = 0;  // buffer cells
  float cos_view_ = 0;
  float R_[9] = {}, t_[3] = {};  // the view in hand
  // Per cell: splats, their depths' sum, the nearest and the next nearest depth.
  std::pmr::vector<float> count_, sum_, d1_, d2_;
  // Per point in the view in hand: its cell when it is to be tested there (-1: not), its depth.
  std::pmr::vector<std::int32_t> cell_;
  std::pmr::vector<float> depth_;
  std::pmr::vector<std::uint8_t> tested_, behind_, front_;
  Phase phase_ = Phase::clear;
  std::size_t view_ = 0, view_step_ = 1, next_ = 0, write_ = 0;
};

}  // namespace magpie::model
