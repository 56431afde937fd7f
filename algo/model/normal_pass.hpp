// The model's last pass: every normal re-estimated from the finished model, the principal axis
// of least spread of the points in the block of grid cells about the point's cell (3x3x3 cells
// of 4 mm: a 12 mm cube), oriented like the normal the point had. The refit (point_refine.hpp)
// fits before the patch expansion, over at most 48 neighbours taken cell by cell, and leaves a
// point it cannot fit with its dense triangle's normal (a chord's: 15-30 degrees off on a
// curved surface); the expansion's points carry their seed's. On the banana at 60 views 5341
// of 13422 points kept their triangle's normal, and the model's median normal error was
// 16.8 degrees where a fit over the finished points gives 9-10.
// Cost: each point's moments go into its cell once, then each occupied cell's normal is fitted
// once from its block (27 cell look-ups and a 3x3 eigen-solve), then each point takes its
// cell's: the work is the points plus the cells, whatever the neighbourhoods hold.
//
// Resumable: step() bins the points, fits the cells and writes the normals in chunks until the
// budget's deadline. Memory (from `mr`): an open-addressing table of a slot (64 bytes) for every
// eighth point (4096 at least); a cell that finds no room keeps its points' normals.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct NormalPassParams {
  bool enabled = false;
  double cell_m = 0.004;      // grid cell edge
  int min_points = 12;        // in the block: fewer leave the normals as they are
  double max_flatness = 0.3;  // least over middle eigenvalue above this: no surface patch (a corner, noise)
  // A block normal more than this from the point's own (degrees) is not taken: across an edge
  // of a box the block holds two faces and its normal lies between them. 0: any.
  double max_turn_deg = 0;
  int chunk = 2048;           // points, or slots / 8, between deadline checks
};

struct NormalPassStats {
  long points = 0, cells = 0, fitted_cells = 0, changed = 0, turned_away = 0;
  bool skipped = false;  // the table filled: cells past it kept their normals
};

class NormalPass {
 public:
  NormalPass(std::pmr::vector<pc::OrientedPoint>& pts, const NormalPassParams& p, std::pmr::memory_resource* mr);
  StepState step(const Budget& budget);
  const NormalPassStats& stats() const { return st_; }

 private:
  struct Slot {
    std::uint64_t key = 0;  // 0: empty
    std::int32_t count = 0;
    float s[3] = {0, 0, 0};              // sum of (x - corner)
    float ss[6] = {0, 0, 0, 0, 0, 0};    // sum of (x - corner)(x - corner)^T: xx xy xz yy yz zz
    float n[3] = {0, 0, 0};              // the block's normal, once fitted
    std::uint8_t fitted = 0;
  };
  enum class Phase { bin, fit, write, done };
  void unit();
  std::size_t find(std::uint64_t key) const;
  Slot* insert(std::uint64_t key);
  Vec3 corner(std::uint64_t key) const;
  void fit(Slot& c) const;

  std::pmr::vector<pc::OrientedPoint>& pts_;
  NormalPassParams p_;
  NormalPassStats st_;
  std::pmr::vector<Slot> slots_;
  std::uint64_t mask_ = 0;
  Phase phase_ = Phase::bin;
  std::size_t next_ = 0;
};

}  // namespace magpie::model
