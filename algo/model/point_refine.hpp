// After all dense pairs are merged: each point's normal re-estimated from its neighbours across
// every pair (principal axis of least spread of the points within `radius`), oriented like the
// triangle normal it had (towards the cameras that saw it), and isolated points dropped.
// A pair's triangle normal comes from three sparse points a few mm to cm apart, so on curved
// or finely tracked surfaces (banana, drill, apple) it is off by 15-30 degrees; the merged
// neighbourhood of many pairs is far denser. A point with fewer than min_neighbours others
// within the radius is isolated (dropped when drop_isolated is set); it, and a point whose
// neighbourhood is no surface patch, is fitted over fallback_radius, else keeps its normal.
//
// Resumable: step() sorts the points into grid cells (their keys a chunk at a time, chunks
// sorted, then merged a chunk of output at a time: at 200k points a one-call sort took 8-17 ms),
// treats points in chunks, runs the layer check (layer_check.hpp) on the refit normals in its
// own chunks, then removes the dropped ones in chunks, until the budget's deadline.
// Normals are rewritten in place (a fit reads positions only). Scratch (16 bytes and a flag per
// point) comes from the given resource.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <optional>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/model/layer_check.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct PointRefineParams {
  bool enabled = true;
  double radius = 0.004;     // m, neighbourhood of the normal fit and of the isolation test
  int min_neighbours = 6;    // fewer others within the radius: isolated (its triangle normal stays)
  // Drop the isolated points. Off: on the banana and the apple (134 views) they are few (500 of
  // 10000) but hold 11-14 % of the coverage, the sparsely matched lower sides.
  bool drop_isolated = false;
  // A point further than this from the plane its neighbours (other pairs) fit is a match no
  // other pair agrees with: dropped (0 = off).
  double max_plane_dist = 0.0015;
  int max_neighbours = 48;   // the fit uses at most this many (the nearest cells first)
  // A point with too few neighbours within `radius`, or whose neighbours there make no patch
  // (a sparsely matched, weakly textured surface: the banana's top and sides, where a pair's
  // points lie along strips) is fitted over this wider neighbourhood instead
  // (0 = off; at most twice the radius: the grid has cells of `radius`). Its fit is not used
  // to drop it: a wide patch of a curved surface leaves its centroid off the point's plane.
  double fallback_radius = 0.008;
  int chunk = 512;           // points between deadline checks
  int sort_chunk = 8192;     // index entries per key / sort / merge / removal unit
  // After the refit: of two same-facing layers a few mm apart, the weakly supported one goes.
  LayerCheckParams layers;
};

struct PointRefineStats {
  long points = 0, refit = 0, isolated = 0, off_surface = 0;
  long layered = 0;  // dropped as a weak second layer (LayerCheck)
  LayerCheckStats layers;
  long refit_wide = 0;  // of `refit`, over the fallback radius
};

class PointRefiner {
 public:
  PointRefiner(std::pmr::vector<pc::OrientedPoint>& pts, const PointRefineParams& p, std::pmr::memory_resource* mr);
  StepState step(const Budget& budget);
  const PointRefineStats& stats() const { return st_; }
  // Optional, before the first step(): per point kept (in the output's order), the signed
  // distance along its refit normal from the point to the plane its neighbours fit within
  // `radius`, or NaN when it was not fitted at that radius (too few neighbours, no patch) or
  // was dropped. The patch expansion grows only from fitted points, from their plane.
  void set_plane_offsets(std::pmr::vector<float>* out) { offsets_ = out; }

 private:
  enum class Phase { keys, runs, merge, refine, layers, compact, done };
  std::uint64_t key_of(const Vec3& x) const;
  void refine_point(std::size_t i);
  void unit();
  void merge_unit();
  // Moments about xi of the others within r (cells up to `reach` away); their count.
  int gather(std::size_t i, const Vec3& xi, double r, int reach, Vec3& s, Mat3& ss) const;
  bool fit_normal(int n, const Vec3& s, const Mat3& ss, Vec3& normal, Vec3& mean) const;

  std::pmr::vector<pc::OrientedPoint>& pts_;
  PointRefineParams p_;
  PointRefineStats st_;
  struct Cell {
    std::uint64_t key;
    std::uint32_t index;
    bool operator<(const Cell& o) const { return key < o.key || (key == o.key && index < o.index); }
  };
  std::pmr::vector<Cell> cells_;  // (cell key, point index), sorted: a cell's points are a range
  std::pmr::vector<Cell> merged_; // the merge's other buffer
  std::pmr::vector<std::uint8_t> drop_;  // 1 isolated, 2 off its neighbours' surface
  std::pmr::memory_resource* mr_;
  std::pmr::vector<float>* offsets_ = nullptr;
  std::optional<LayerCheck> layers_;  // after every point is refit
  Phase phase_ = Phase::keys;
  std::size_t next_ = 0, write_ = 0;
  std::size_t width_ = 0;         // merge: sorted runs of this length are merged pairwise
  std::size_t left_ = 0, right_ = 0;  // merge: read positions in the pair's two runs
};

}  // namespace magpie::model
