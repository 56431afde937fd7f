// RenderAsset: the per-mesh work done once at scene load, never per frame.
#include <algorithm>
#include <cmath>

#include "boards/emulator/renderer.hpp"

namespace magpie::emu {
namespace {

// 2x2 box filter (an odd last row/column is folded into its neighbour).
img::Image8 half_size(const img::Image8& src) {
  img::Image8 dst;
  dst.width = std::max(1, src.width / 2);
  dst.height = std::max(1, src.height / 2);
  dst.channels = 3;
  dst.pixels.resize(static_cast<std::size_t>(dst.width) * dst.height * 3);
  for (int y = 0; y < dst.height; ++y) {
    const std::uint8_t* r0 = src.row(std::min(2 * y, src.height - 1));
    const std::uint8_t* r1 = src.row(std::min(2 * y + 1, src.height - 1));
    std::uint8_t* d = dst.row(y);
    for (int x = 0; x < dst.width; ++x) {
      const int a = 3 * std::min(2 * x, src.width - 1), b = 3 * std::min(2 * x + 1, src.width - 1);
      for (int c = 0; c < 3; ++c) d[3 * x + c] = static_cast<std::uint8_t>((r0[a + c] + r0[b + c] + r1[a + c] + r1[b + c] + 2) / 4);
    }
  }
  return dst;
}

}  // namespace

Result<RenderAsset> RenderAsset::make(const mesh::Mesh& m) {
  MAGPIE_TRY(mesh::validate(m));
  RenderAsset a;
  a.mesh_ = &m;
  if (m.textured()) {
    const img::Image8* prev = &m.texture;
    while (std::min(prev->width, prev->height) >= 16) {
      a.mips_.push_back(half_size(*prev));
      prev = &a.mips_.back();
    }
  }
  // Area-weighted vertex normals, then per corner: the vertex normal unless the face bends
  // away from it by more than 45 degrees (a crease), where the face normal is kept.
  std::vector<Eigen::Vector3f> vn(m.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& f : m.faces) {
    const Eigen::Vector3f n = (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
    for (auto i : f) vn[i] += n;
  }
  for (auto& n : vn)
    if (n.norm() > 0) n.normalize();
  const float crease_cos = std::cos(45.0f * 3.14159265f / 180.0f);
  a.corner_normals_.reserve(3 * m.faces.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const Eigen::Vector3f fn = mesh::face_normal(m, f);
    for (auto i : m.faces[f]) a.corner_normals_.push_back(vn[i].dot(fn) >= crease_cos ? vn[i] : fn);
  }
  return a;
}

}  // namespace magpie::emu
