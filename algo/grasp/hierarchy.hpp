// The paper's §5 hierarchy: level B cells are w x w x w A voxels, kept when at least
// `min_similar` of their A voxels lie within `angle` of the cell's mean normal; level C is
// built likewise from B cells. Every cell keeps the contiguous range of A voxels it holds
// (A voxels are stored sorted by C then B cell), and a bounding sphere and normal cone so the
// planner can bound the score of any grasp seeded inside it.
#pragma once
#include <cstdint>
#include <span>

#include "algo/grasp/voxel_model.hpp"

namespace magpie::grasp {

struct HierarchyParams {
  int w = 2;                // cell edge ratio B:A and C:B
  double angle_deg = 30.0;  // "similar orientation"
  int min_similar_b = 4;    // of up to w^3 = 8 A voxels (a flat 2x2 patch)
  int min_similar_c = 3;    // of up to 8 B cells
};

struct Cell {
  std::int32_t first = 0, count = 0;  // range in Hierarchy::order (A) or Hierarchy::b (B children)
  std::int32_t a_first = 0, a_count = 0;  // A voxels held, range in Hierarchy::order
  Eigen::Vector3f centre;  // mean of the A voxel positions
  Eigen::Vector3f normal;  // unit mean normal of the similar members
  float radius = 0;        // max distance of a held A voxel from centre
  float cone = 0;          // max angle [rad] of a held A normal from `normal`
  std::int32_t similar = 0;
  bool kept = false;
};

struct Hierarchy {
  std::span<std::int32_t> order;  // A voxel indices, grouped by C then B cell
  std::span<Cell> b;              // grouped by C cell
  std::span<Cell> c;
  // The C cells' bounding spheres again, one array per coordinate: the culls that test every C
  // cell (the planner's gather, hand_collides) run over them four cells at a time.
  std::span<float> c_x, c_y, c_z, c_r;
  int kept_b = 0, kept_c = 0;
};

Result<Hierarchy> build_hierarchy(const VoxelModel& m, const HierarchyParams& p, Arena& arena);

}  // namespace magpie::grasp
