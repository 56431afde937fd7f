// Tiny hand-made meshes for mesh and renderer tests (known volume, known faces).
#pragma once
#include <string>

#include "algo/mesh/mesh.hpp"

namespace magpie::test {

// Axis-aligned box [lo, hi], 12 triangles wound counter-clockwise from outside.
inline mesh::Mesh box_mesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  mesh::Mesh m;
  m.name = "test_box";
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
  // Quads (counter-clockwise seen from outside), each as two triangles.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
  }
  return m;
}

// Writes text to a file (test fixtures).
void write_text(const std::string& path, const std::string& text);

}  // namespace magpie::test
