// Triangle meshes with an optional texture: the emulator's true objects (YCB scans, built-in
// shapes) and the source of ground-truth samples in tests. Units: metres.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "algo/core/result.hpp"
#include "algo/image/png_io.hpp"

namespace magpie::mesh {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector2f> uvs;               // texture coordinates, OBJ convention (v up)
  std::vector<std::array<std::int32_t, 3>> faces;     // vertex indices, counter-clockwise seen from outside
  std::vector<std::array<std::int32_t, 3>> face_uvs;  // uv indices (empty when untextured)
  img::Image8 texture;                            // RGB; empty when untextured
  std::string name;
  // Optional per-corner normals from OBJ `vn` (empty when the file has none; geometry code
  // uses the face normal from the winding, which is what a closed scan can be trusted for).
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::array<std::int32_t, 3>> face_normals;
  std::array<std::uint8_t, 3> color{180, 180, 180};  // RGB of an untextured mesh

  bool textured() const { return !texture.pixels.empty() && face_uvs.size() == faces.size(); }
};

// Loads an OBJ (v/vt/vn/f, polygons fanned into triangles, negative indices) with the MTL's
// map_Kd PNG texture. Missing or corrupt files give not_found / corrupt_data with the path.
// One texture per mesh: the first material that names a map_Kd supplies it.
Result<Mesh> load_obj(const std::string& path);

// Axis-aligned bounds of the vertices, in the mesh frame or after a pose (object -> world).
// Placing an object on a table: pose.translation().z() -= bounds(mesh, pose).lo.z() - table_z.
struct Aabb {
  Eigen::Vector3f lo{0, 0, 0}, hi{0, 0, 0};
  Eigen::Vector3f size() const { return hi - lo; }
  Eigen::Vector3f centre() const { return 0.5f * (lo + hi); }
};
Aabb bounds(const Mesh& m);
Aabb bounds(const Mesh& m, const Eigen::Isometry3d& pose);

// Geometric face normal (unit, from the winding) and area of face f.
Eigen::Vector3f face_normal(const Mesh& m, std::size_t f);
double face_area(const Mesh& m, std::size_t f);

// Checks that every index is in range; load_obj and the built-in shapes pass it.
Status validate(const Mesh& m);

}  // namespace magpie::mesh
