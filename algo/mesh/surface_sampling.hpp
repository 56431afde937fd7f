// Area-weighted random points on a mesh surface with the outward face normal: ground truth
// for modeling and grasp-planning tests (what a perfect reconstruction would have produced).
#pragma once
#include <cstdint>
#include <vector>

#include "algo/mesh/mesh.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::mesh {

// `count` points, uniform over the surface area (each triangle gets points in proportion to
// its area), normals from the winding (outward for a counter-clockwise closed mesh), colour
// from the texture when there is one. Same mesh + seed -> the same points on every machine.
// Frame: the mesh's own; pass `pose` (object -> world) to get world-frame points.
std::vector<pc::OrientedPoint> sample_surface(const Mesh& m, std::size_t count, std::uint64_t seed,
                                              const Eigen::Isometry3d& pose = Eigen::Isometry3d::Identity());

// Bilinear texture lookup at an OBJ uv (v up, wrapping), RGB 0..255.
Eigen::Vector3f sample_texture(const img::Image8& tex, float u, float v);

}  // namespace magpie::mesh
