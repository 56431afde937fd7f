#include "algo/mesh/surface_sampling.hpp"

#include <algorithm>
#include <cmath>

#include "algo/mesh/seeded_rng.hpp"

namespace magpie::mesh {

Eigen::Vector3f sample_texture(const img::Image8& tex, float u, float v) {
  if (tex.pixels.empty()) return {255, 255, 255};
  // OBJ v runs up from the bottom row; image rows run down.
  const float fx = (u - std::floor(u)) * tex.width - 0.5f;
  const float fy = (1.0f - (v - std::floor(v))) * tex.height - 0.5f;
  const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
  const float ax = fx - x0, ay = fy - y0;
  auto px = [&](int x, int y) {
    x = ((x % tex.width) + tex.width) % tex.width;
    y = std::clamp(y, 0, tex.height - 1);
    const std::uint8_t* p = tex.row(y) + 3 * x;
    return Eigen::Vector3f(p[0], p[1], p[2]);
  };
  return (1 - ay) * ((1 - ax) * px(x0, y0) + ax * px(x0 + 1, y0)) +
         ay * ((1 - ax) * px(x0, y0 + 1) + ax * px(x0 + 1, y0 + 1));
}

std::vector<pc::OrientedPoint> sample_surface(const Mesh& m, std::size_t count, std::uint64_t seed,
                                              const Eigen::Isometry3d& pose) {
  std::vector<pc::OrientedPoint> out;
  if (m.faces.empty() || count == 0) return out;
  std::vector<double> cdf(m.faces.size());
  double total = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) cdf[f] = (total += face_area(m, f));
  if (!(total > 0)) return out;

  const Eigen::Isometry3f pf = pose.cast<float>();
  const bool textured = m.textured();
  SeededRng rng(seed);
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double pick = rng.uniform() * total;
    const auto f = static_cast<std::size_t>(std::upper_bound(cdf.begin(), cdf.end(), pick) - cdf.begin());
    const std::size_t face = std::min(f, m.faces.size() - 1);
    // Uniform point in a triangle: the square-root warp of two uniforms.
    const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
    const float wa = static_cast<float>(1 - r1), wb = static_cast<float>(r1 * (1 - r2)),
                wc = static_cast<float>(r1 * r2);
    const auto& t = m.faces[face];
    const Eigen::Vector3f p = pf * (wa * m.vertices[t[0]] + wb * m.vertices[t[1]] + wc * m.vertices[t[2]]);
    const Eigen::Vector3f n = pf.linear() * face_normal(m, face);
    pc::OrientedPoint op;
    op.x = p.x(), op.y = p.y(), op.z = p.z();
    op.nx = n.x(), op.ny = n.y(), op.nz = n.z();
    if (textured) {
      const auto& tu = m.face_uvs[face];
      const Eigen::Vector2f uv = wa * m.uvs[tu[0]] + wb * m.uvs[tu[1]] + wc * m.uvs[tu[2]];
      const Eigen::Vector3f c = sample_texture(m.texture, uv.x(), uv.y());
      op.r = static_cast<std::uint8_t>(std::lround(std::clamp(c.x(), 0.f, 255.f)));
      op.g = static_cast<std::uint8_t>(std::lround(std::clamp(c.y(), 0.f, 255.f)));
      op.b = static_cast<std::uint8_t>(std::lround(std::clamp(c.z(), 0.f, 255.f)));
      op.has_color = true;
    }
    out.push_back(op);
  }
  return out;
}

}  // namespace magpie::mesh
