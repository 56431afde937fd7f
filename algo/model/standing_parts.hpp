// What stands on the desk (desk segmentation's last pass): the cropped points binned in a coarse
// grid in the desk plane's frame, cells linked into parts when they lie within `link_cells` of
// each other, and only the parts an object on the desk can be kept: the largest, and every part
// reaching down to within `support_m` of the desk. A sheet of wrong matches floating above the
// object (seen on the YCB apple in the mission: 709 points in a vertical sheet 8 cm above its
// top, which the planner's volumetric fill then extended down to the desk, so every grasp
// collided) touches neither. Gaps in coverage narrower than the link distance keep an object's
// pieces together; a piece further away is kept when it stands on the desk itself.
//
// Resumable: binning and compaction a chunk of points at a time, the labelling a bounded number
// of cells at a time. Memory (from `mr`): two 32-bit words per grid cell (36 000 cells for the
// default crop: radius 0.15 m, height 0.40 m at 1 cm) and three per occupied cell.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <span>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct StandingPartsParams {
  double cell_m = 0.01;     // grid cell edge; 0: the pass is off
  int link_cells = 2;       // cells within this many cells (Chebyshev) belong to the same part
  double support_m = 0.02;  // a part whose lowest cell starts this close to the desk stands on it
  int chunk_points = 8192;  // points per binning / compaction unit
  int chunk_cells = 4096;   // cells visited per labelling unit
};

struct StandingPartsStats {
  int parts = 0, kept_parts = 0;
  long removed = 0;  // points in parts that neither are the largest nor reach the desk
};

// The desk plane as DeskSegmenter found it: normal . x + offset = 0, normal towards the object;
// `foot` the object position's foot on it. Points must already lie within `radius` of the foot
// (in the plane) and between 0 and `height` above it (others are kept untouched).
struct DeskFrame {
  Vec3 normal = Vec3::UnitZ();
  double offset = 0;
  Vec3 foot = Vec3::Zero();
  double radius = 0.15;
  double height = 0.40;
};

class StandingParts {
 public:
  // Compacts `pts` in place: the kept points end up first, in their order; size() says how
  // many once the pass is done. `pts` must not change meanwhile.
  StandingParts(std::span<pc::OrientedPoint> pts, const DeskFrame& desk, const StandingPartsParams& p,
                std::pmr::memory_resource* mr = std::pmr::get_default_resource());
  StepState step(const Budget& budget);
  // One bounded unit of work (a chunk of points or cells); true once the pass is complete.
  bool advance();
  const StandingPartsStats& stats() const { return st_; }
  std::size_t size() const { return phase_ == Phase::done ? write_ : pts_.size(); }

 private:
  enum class Phase { bin, label, decide, compact, done };
  void unit();
  void label_unit();
  int cell_of(const pc::OrientedPoint& q) const;  // -1: outside the grid

  std::span<pc::OrientedPoint> pts_;
  DeskFrame desk_;
  StandingPartsParams p_;
  StandingPartsStats st_;
  Vec3 u_ = Vec3::UnitX(), v_ = Vec3::UnitY();  // in-plane axes
  int nu_ = 0, nv_ = 0, nh_ = 0;
  std::pmr::vector<std::int32_t> count_;  // points per cell
  std::pmr::vector<std::int32_t> part_;   // part of each cell (-1: none yet)
  std::pmr::vector<std::int32_t> queue_;  // cells of the part being labelled
  std::pmr::vector<std::int32_t> part_points_, part_low_;  // per part: points, lowest height cell
  std::pmr::vector<std::uint8_t> keep_;   // per part
  Phase phase_ = Phase::bin;
  std::size_t next_ = 0, write_ = 0;
  int scan_ = 0;                 // labelling: next cell to start a part from
  std::size_t head_ = 0;         // labelling: queue cursor of the open part (queue_ empty: none)
};

}  // namespace magpie::model
