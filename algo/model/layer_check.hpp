// Same-facing layers. Along its normal, a closed surface seen from outside never has a second
// surface facing the same way a few mm in front of or behind it (between two such sheets an
// opposite-facing one would have to lie). A dense pair's wrong correspondence fills whole
// triangles a few mm off the true surface: on the mission's box, a 5 mm sheet off one side
// (330 of 72k points) turned the planner's seat 3.4 degrees and the pads closed on an edge.
//
// The points are binned into `cell` cubes (count, mean position, mean normal). From each
// coherent cell the check probes along its mean normal, `min_gap`..`max_gap` in front and
// behind; a coherent cell there facing the same way is the other layer. Each layer's support
// is the count of same-facing points in the 3x3x3 cells around it; the layer with less than
// `support_ratio` of the other's is marked, and its same-facing points are dropped, with the
// points of neighbouring cells that lie in its plane (a sheet's rim cells hold too few points to
// be judged). Layers with comparable support (a real step in the surface) are both kept.
//
// Resumable: step() bins points, then judges cells, in chunks until the budget's deadline.
// The cells are an open-addressed table from the given resource (40 bytes a slot, a slot for
// every fourth point rounded up to a power of two); should it fill past 7/8, the check is
// skipped and says so.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <span>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct LayerCheckParams {
  bool enabled = true;
  double cell = 0.002;          // m, bin edge
  double min_gap = 0.004;       // m, nearest other layer looked for along the normal
  double max_gap = 0.0075;      // m, farthest
  double cos_agree = 0.8;       // two normals face the same way (about 37 degrees)
  double min_coherence = 0.7;   // |sum of normals| / count for a cell to have a direction
  double support_ratio = 0.5;   // a layer with less than this of the other's support is wrong
  bool rim = false;             // also drop the points of unjudged neighbour cells in a marked sheet
  int chunk = 2048;             // points or cells between deadline checks
};

struct LayerCheckStats {
  long cells = 0, pairs = 0, cells_marked = 0;
  bool skipped = false;  // too many cells for the table
};

class LayerCheck {
 public:
  LayerCheck(std::span<const pc::OrientedPoint> pts, const LayerCheckParams& p, std::pmr::memory_resource* mr);
  StepState step(const Budget& budget);
  // After step() returned done: point i belongs to a marked layer.
  bool drops(std::size_t i) const;
  const LayerCheckStats& stats() const { return st_; }

 private:
  struct Slot {
    std::uint64_t key = 0;  // 0: empty (keys carry a set top bit)
    std::int32_t count = 0;
    float n[3] = {0, 0, 0};  // normal sum
    float x[3] = {0, 0, 0};  // position sum
    std::uint8_t marked = 0;  // kNone8, kMarked or kNearMarked
  };
  static constexpr std::uint8_t kNone8 = 0, kMarked = 1, kNearMarked = 2;
  std::uint64_t key_of(const Vec3& x) const;
  static constexpr std::size_t kNone = ~std::size_t{0};
  std::size_t find(std::uint64_t key) const;  // the key's slot, or kNone
  Slot* insert(std::uint64_t key);
  bool direction(const Slot& s, Vec3& m) const;  // mean normal of a coherent cell
  long support(std::uint64_t key, const Vec3& m) const;
  // Calls f(slot) for the occupied cells of the 3x3x3 block around `key` (the cell itself
  // included) until f returns true; says whether one did.
  template <class F>
  bool for_each_neighbour(std::uint64_t key, F&& f) const;
  void judge(Slot& c);
  void mark(std::size_t slot);

  std::span<const pc::OrientedPoint> pts_;
  LayerCheckParams p_;
  LayerCheckStats st_;
  std::pmr::vector<Slot> slots_;
  std::pmr::vector<std::size_t> marked_;  // slots marked, in order
  std::uint64_t mask_ = 0;
  std::size_t next_point_ = 0, next_slot_ = 0, next_marked_ = 0;
  bool done_ = false;
};

}  // namespace magpie::model
