// Triangle meshes with an optional texture: the emulator's true objects (YCB scans, built-in
// shapes) and the source of ground-truth samples in tests. Units: metres.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "algo/core/result.hpp"
#include "algo/image/png_io.hpp"

namespace magpie::mesh {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector2f> uvs;               // texture coordinates, OBJ convention (v up)
  std::vector<std::array<std::int32_t, 3>> faces;     // vertex indices
  std::vector<std::array<std::int32_t, 3>> face_uvs;  // uv indices (empty when untextured)
  img::Image8 texture;                            // RGB; empty when untextured
  std::string name;
};

// Loads an OBJ (v/vt/vn/f, polygons fanned into triangles, negative indices) with the MTL's
// map_Kd PNG texture. Missing or corrupt files give not_found / corrupt_data with the path.
Result<Mesh> load_obj(const std::string& path);

}  // namespace magpie::mesh
