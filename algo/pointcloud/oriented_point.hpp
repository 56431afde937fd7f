// Oriented points: the data contract between modeling and grasp planning (ARCHITECTURE.md,
// "Data contracts"). Floats keep a 100k-point model at ~2.8 MB; metres, world frame.
#pragma once
#include <cstdint>
#include <vector>

namespace magpie::pc {

struct OrientedPoint {
  float x = 0, y = 0, z = 0;     // position [m]
  float nx = 0, ny = 0, nz = 0;  // unit normal pointing out of the object
  std::uint8_t r = 0, g = 0, b = 0;
  bool has_color = false;
};

// What a PLY file held: its points and which optional properties it carried.
struct PointCloud {
  std::vector<OrientedPoint> points;
  bool has_normals = false;  // every vertex had nx ny nz
  bool has_color = false;    // every vertex had red green blue
};

}  // namespace magpie::pc
