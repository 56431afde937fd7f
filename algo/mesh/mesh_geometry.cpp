// Bounds, face normals/areas and index validation for Mesh.
#include <cmath>
#include <limits>

#include "algo/mesh/mesh.hpp"

namespace magpie::mesh {

Aabb bounds(const Mesh& m) { return bounds(m, Eigen::Isometry3d::Identity()); }

Aabb bounds(const Mesh& m, const Eigen::Isometry3d& pose) {
  Aabb b;
  if (m.vertices.empty()) return b;
  constexpr float inf = std::numeric_limits<float>::infinity();
  b.lo.setConstant(inf);
  b.hi.setConstant(-inf);
  const Eigen::Isometry3f pf = pose.cast<float>();
  for (const auto& v : m.vertices) {
    const Eigen::Vector3f w = pf * v;
    b.lo = b.lo.cwiseMin(w);
    b.hi = b.hi.cwiseMax(w);
  }
  return b;
}

Eigen::Vector3f face_normal(const Mesh& m, std::size_t f) {
  const auto& t = m.faces[f];
  const Eigen::Vector3f n = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
  const float len = n.norm();
  return len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f(0, 0, 0);
}

double face_area(const Mesh& m, std::size_t f) {
  const auto& t = m.faces[f];
  const Eigen::Vector3d a = m.vertices[t[0]].cast<double>();
  const Eigen::Vector3d b = m.vertices[t[1]].cast<double>();
  const Eigen::Vector3d c = m.vertices[t[2]].cast<double>();
  return 0.5 * (b - a).cross(c - a).norm();
}

Status validate(const Mesh& m) {
  const auto nv = static_cast<std::int32_t>(m.vertices.size());
  const auto nt = static_cast<std::int32_t>(m.uvs.size());
  const auto nn = static_cast<std::int32_t>(m.normals.size());
  for (const auto& f : m.faces)
    for (auto i : f)
      if (i < 0 || i >= nv) return Error::make(Err::corrupt_data, "mesh '%s': vertex index %d out of range", m.name.c_str(), i);
  if (!m.face_uvs.empty()) {
    if (m.face_uvs.size() != m.faces.size())
      return Error::make(Err::corrupt_data, "mesh '%s': %zu uv faces for %zu faces", m.name.c_str(), m.face_uvs.size(), m.faces.size());
    for (const auto& f : m.face_uvs)
      for (auto i : f)
        if (i < 0 || i >= nt) return Error::make(Err::corrupt_data, "mesh '%s': uv index %d out of range", m.name.c_str(), i);
  }
  if (!m.face_normals.empty()) {
    if (m.face_normals.size() != m.faces.size())
      return Error::make(Err::corrupt_data, "mesh '%s': normal faces do not match faces", m.name.c_str());
    for (const auto& f : m.face_normals)
      for (auto i : f)
        if (i < 0 || i >= nn) return Error::make(Err::corrupt_data, "mesh '%s': normal index %d out of range", m.name.c_str(), i);
  }
  for (const auto& v : m.vertices)
    if (!v.allFinite()) return Error::make(Err::corrupt_data, "mesh '%s': non-finite vertex", m.name.c_str());
  if (!m.texture.pixels.empty() &&
      (m.texture.channels != 3 ||
       m.texture.pixels.size() != static_cast<std::size_t>(m.texture.width) * m.texture.height * 3))
    return Error::make(Err::corrupt_data, "mesh '%s': texture is not a packed RGB image", m.name.c_str());
  return ok_status();
}

}  // namespace magpie::mesh
