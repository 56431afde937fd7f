#include "algo/mesh/builtin_objects.hpp"

#include <cmath>

#include "algo/mesh/procedural_texture.hpp"

namespace magpie::mesh {
namespace {

constexpr std::string_view kNames[] = {"box", "can", "bottle", "plain"};
constexpr float kTwoPi = 6.28318530717958647692f;

LabelStyle style_for(std::uint64_t seed, int w, int h) {
  // A few palettes so objects of different seeds look unlike one another.
  static constexpr std::uint8_t palettes[4][3][3] = {
      {{230, 200, 60}, {180, 30, 40}, {20, 20, 30}},
      {{60, 120, 200}, {240, 240, 240}, {10, 30, 60}},
      {{200, 60, 40}, {250, 220, 120}, {40, 10, 10}},
      {{80, 170, 90}, {250, 250, 230}, {20, 40, 20}},
  };
  LabelStyle s;
  s.width = w;
  s.height = h;
  const auto& p = palettes[seed % 4];
  for (int k = 0; k < 3; ++k) s.base[k] = p[0][k], s.accent[k] = p[1][k], s.ink[k] = p[2][k];
  return s;
}

}  // namespace

std::span<const std::string_view> builtin_names() { return kNames; }

Result<Mesh> make_builtin(std::string_view name, std::uint64_t seed) {
  if (name == "box") return make_box({0.06f, 0.10f, 0.15f}, seed, true);
  if (name == "can") return make_can(0.033f, 0.10f, seed);
  if (name == "bottle") return make_bottle(seed);
  if (name == "plain") return make_box({0.06f, 0.10f, 0.15f}, seed, false);
  return Error::make(Err::not_found, "no built-in object '%.*s' (box, can, bottle, plain)",
                     static_cast<int>(name.size()), name.data());
}

Mesh make_box(const Eigen::Vector3f& size, std::uint64_t seed, bool textured) {
  Mesh m;
  m.name = textured ? "builtin_box" : "builtin_plain";
  const Eigen::Vector3f lo(-size.x() / 2, -size.y() / 2, 0), hi(size.x() / 2, size.y() / 2, size.z());
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
  // Faces as quads, counter-clockwise from outside, listed so corner 0->1 runs along the
  // texture's u and 0->3 along its v (labels upright on the four sides).
  const int quads[6][4] = {
      {0, 1, 5, 4},  // -y side
      {1, 3, 7, 5},  // +x side
      {3, 2, 6, 7},  // +y side
      {2, 0, 4, 6},  // -x side
      {4, 5, 7, 6},  // top
      {2, 3, 1, 0},  // bottom
  };
  if (textured) {
    // Atlas of 3 x 2 cells, one per face, so no two faces carry the same print.
    m.texture = make_label_texture(style_for(seed, 1536, 1024), seed);
    for (int f = 0; f < 6; ++f) {
      const float u0 = (f % 3) / 3.0f, v0 = (f / 3) / 2.0f, du = 1 / 3.0f, dv = 0.5f;
      const float e = 0.002f;  // keep bilinear taps inside the cell
      m.uvs.emplace_back(u0 + e, v0 + e);
      m.uvs.emplace_back(u0 + du - e, v0 + e);
      m.uvs.emplace_back(u0 + du - e, v0 + dv - e);
      m.uvs.emplace_back(u0 + e, v0 + dv - e);
    }
  } else {
    m.color = {170, 170, 175};
  }
  for (int f = 0; f < 6; ++f) {
    const auto& q = quads[f];
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
    if (textured) {
      const int t = 4 * f;
      m.face_uvs.push_back({t, t + 1, t + 2});
      m.face_uvs.push_back({t, t + 2, t + 3});
    }
  }
  return m;
}

Mesh make_lathe(std::span<const Eigen::Vector2f> profile, int segments, img::Image8 texture, std::string name) {
  Mesh m;
  m.name = std::move(name);
  m.texture = std::move(texture);
  const int rings = static_cast<int>(profile.size());
  // v runs along the profile's arc length (bottom 0, top 1); u once around.
  std::vector<float> arc(rings, 0.f);
  for (int i = 1; i < rings; ++i) arc[i] = arc[i - 1] + (profile[i] - profile[i - 1]).norm();
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j <= segments; ++j) {
      const float a = kTwoPi * j / segments;
      if (j < segments) m.vertices.emplace_back(profile[i].x() * std::cos(a), profile[i].x() * std::sin(a), profile[i].y());
      m.uvs.emplace_back(static_cast<float>(j) / segments, arc[i] / arc[rings - 1]);
    }
  }
  auto vid = [&](int i, int j) { return i * segments + (j % segments); };
  auto tid = [&](int i, int j) { return i * (segments + 1) + j; };
  for (int i = 0; i + 1 < rings; ++i) {
    const bool low_axis = profile[i].x() <= 0, high_axis = profile[i + 1].x() <= 0;
    for (int j = 0; j < segments; ++j) {
      // Quad (i,j) (i,j+1) (i+1,j+1) (i+1,j): counter-clockwise from outside.
      if (!low_axis) {
        m.faces.push_back({vid(i, j), vid(i, j + 1), vid(i + 1, j + 1)});
        m.face_uvs.push_back({tid(i, j), tid(i, j + 1), tid(i + 1, j + 1)});
      }
      if (!high_axis) {
        m.faces.push_back({vid(i, j), vid(i + 1, j + 1), vid(i + 1, j)});
        m.face_uvs.push_back({tid(i, j), tid(i + 1, j + 1), tid(i + 1, j)});
      }
    }
  }
  return m;
}

Mesh make_can(float radius, float height, std::uint64_t seed, int segments) {
  // A rolled rim at top and bottom (2 mm) and slightly recessed lids, like a food can.
  const float rim = 0.002f;
  const Eigen::Vector2f profile[] = {{0, rim}, {radius - rim, rim}, {radius - rim, 0}, {radius, 0},
                                     {radius, height},  {radius - rim, height}, {radius - rim, height - rim},
                                     {0, height - rim}};
  return make_lathe(profile, segments, make_label_texture(style_for(seed + 1, 2048, 1024), seed), "builtin_can");
}

Mesh make_bottle(std::uint64_t seed, int segments) {
  std::vector<Eigen::Vector2f> p = {{0, 0.003f}, {0.030f, 0.0f}, {0.034f, 0.003f}, {0.035f, 0.008f}, {0.035f, 0.115f}};
  // Shoulder: a quarter-cosine from body radius down to the neck.
  for (int k = 1; k <= 8; ++k) {
    const float t = k / 8.0f;
    p.emplace_back(0.0145f + (0.035f - 0.0145f) * 0.5f * (1 + std::cos(3.14159265f * t)), 0.115f + 0.045f * t);
  }
  const Eigen::Vector2f top[] = {{0.0145f, 0.172f}, {0.0165f, 0.172f}, {0.0165f, 0.190f}, {0, 0.190f}};
  p.insert(p.end(), std::begin(top), std::end(top));
  return make_lathe(p, segments, make_label_texture(style_for(seed + 2, 2048, 1024), seed), "builtin_bottle");
}

}  // namespace magpie::mesh
