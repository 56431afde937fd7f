// Oriented points sampled from known shapes, as the modeling would see an object standing on
// the desk: the whole visible surface, nothing on the underside, Gaussian noise. The built-in
// test and benchmark objects, and ground-truth samples of a mesh (deterministic per seed).
#pragma once
#include <cstdint>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/mesh/mesh.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::grasp {

struct SampleParams {
  double spacing = 0.002;   // mean point spacing [m]
  double noise = 0.001;     // position noise sigma [m]
  double flipped = 0.0;     // fraction of normals flipped (modeling errors)
  std::uint64_t seed = 1;
  Vec3 at = Vec3::Zero();   // where the base centre stands; at.z() = desk top
};

std::vector<pc::OrientedPoint> sample_box(double sx, double sy, double sz, const SampleParams& p);
std::vector<pc::OrientedPoint> sample_cylinder(double radius, double height, const SampleParams& p);
std::vector<pc::OrientedPoint> sample_sphere(double radius, const SampleParams& p);
// Mesh: placed with its lowest vertex on the desk and its x/y centre at `at`; faces whose normal
// points down within 45 degrees and lie within 5 mm of the desk are the unseen underside.
std::vector<pc::OrientedPoint> sample_mesh(const mesh::Mesh& m, const SampleParams& p);

}  // namespace magpie::grasp
