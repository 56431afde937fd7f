#include "algo/mesh/procedural_texture.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "algo/mesh/seeded_rng.hpp"

namespace magpie::mesh {
namespace {

// Value noise on a lattice of random values, smoothly interpolated; summed over octaves.
class ValueNoise {
 public:
  ValueNoise(std::uint64_t seed, int cells) : cells_(cells), lattice_(static_cast<std::size_t>(cells + 1) * (cells + 1)) {
    SeededRng rng(seed);
    for (auto& v : lattice_) v = static_cast<float>(rng.uniform());
  }
  // x, y in [0, 1).
  // x, y in [0, 1); the lattice wraps, so the noise tiles seamlessly.
  float at(float x, float y) const {
    const float fx = x * cells_, fy = y * cells_;
    const int ix = std::min(static_cast<int>(fx), cells_ - 1), iy = std::min(static_cast<int>(fy), cells_ - 1);
    float tx = fx - ix, ty = fy - iy;
    tx = tx * tx * (3 - 2 * tx);
    ty = ty * ty * (3 - 2 * ty);
    auto L = [&](int a, int b) { return lattice_[static_cast<std::size_t>(b % cells_) * (cells_ + 1) + a % cells_]; };
    return (1 - ty) * ((1 - tx) * L(ix, iy) + tx * L(ix + 1, iy)) + ty * ((1 - tx) * L(ix, iy + 1) + tx * L(ix + 1, iy + 1));
  }

 private:
  int cells_;
  std::vector<float> lattice_;
};

struct Canvas {
  img::Image8& im;
  void blend(int x, int y, const std::uint8_t c[3], float a) {
    if (x < 0 || y < 0 || x >= im.width || y >= im.height || a <= 0) return;
    std::uint8_t* p = im.row(y) + 3 * x;
    for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(p[k] + a * (c[k] - p[k])));
  }
  void rect(int x0, int y0, int x1, int y1, const std::uint8_t c[3]) {
    for (int y = std::max(0, y0); y < std::min(im.height, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(im.width, x1); ++x) blend(x, y, c, 1);
  }
  // Anti-aliased thick segment: coverage from the distance to the segment.
  void stroke(float ax, float ay, float bx, float by, float half_width, const std::uint8_t c[3]) {
    const int x0 = static_cast<int>(std::floor(std::min(ax, bx) - half_width - 1));
    const int x1 = static_cast<int>(std::ceil(std::max(ax, bx) + half_width + 1));
    const int y0 = static_cast<int>(std::floor(std::min(ay, by) - half_width - 1));
    const int y1 = static_cast<int>(std::ceil(std::max(ay, by) + half_width + 1));
    const float dx = bx - ax, dy = by - ay, len2 = std::max(dx * dx + dy * dy, 1e-6f);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const float t = std::clamp(((x - ax) * dx + (y - ay) * dy) / len2, 0.f, 1.f);
        const float ex = x - (ax + t * dx), ey = y - (ay + t * dy);
        const float d = std::sqrt(ex * ex + ey * ey);
        blend(x, y, c, std::clamp(half_width + 0.5f - d, 0.f, 1.f));
      }
  }
  void disc(float cx, float cy, float r, const std::uint8_t c[3]) {
    for (int y = static_cast<int>(cy - r - 1); y <= static_cast<int>(cy + r + 1); ++y)
      for (int x = static_cast<int>(cx - r - 1); x <= static_cast<int>(cx + r + 1); ++x) {
        const float d = std::hypot(x - cx, y - cy);
        blend(x, y, c, std::clamp(r + 0.5f - d, 0.f, 1.f));
      }
  }
};

// One text-like glyph: 2-4 strokes between points of a 3x4 grid in a glyph cell.
void glyph(Canvas& cv, SeededRng& rng, float x, float y, float h, const std::uint8_t ink[3]) {
  const float w = 0.6f * h;
  const int strokes = 2 + static_cast<int>(rng.next() % 3);
  auto gx = [&](int i) { return x + w * i / 2.0f; };
  auto gy = [&](int j) { return y + h * j / 3.0f; };
  for (int s = 0; s < strokes; ++s) {
    const int a = static_cast<int>(rng.next() % 12), b = static_cast<int>(rng.next() % 12);
    if (a == b) continue;
    cv.stroke(gx(a % 3), gy(a / 3), gx(b % 3), gy(b / 3), std::max(0.8f, 0.09f * h), ink);
  }
}

}  // namespace

img::Image8 make_label_texture(const LabelStyle& st, std::uint64_t seed) {
  img::Image8 im;
  im.width = st.width;
  im.height = st.height;
  im.channels = 3;
  im.pixels.resize(static_cast<std::size_t>(im.width) * im.height * 3);
  SeededRng rng(seed);

  // 1. Mottled base: three octaves of value noise shading the base colour.
  const ValueNoise n1(rng.next(), 6), n2(rng.next(), 24), n3(rng.next(), 96);
  for (int y = 0; y < im.height; ++y) {
    std::uint8_t* row = im.row(y);
    for (int x = 0; x < im.width; ++x) {
      const float u = (x + 0.5f) / im.width, v = (y + 0.5f) / im.height;
      const float n = 0.5f * n1.at(u, v) + 0.3f * n2.at(u, v) + 0.2f * n3.at(u, v);  // 0..1
      const float k = 0.55f + 0.6f * n;
      for (int c = 0; c < 3; ++c) row[3 * x + c] = static_cast<std::uint8_t>(std::clamp(st.base[c] * k, 0.f, 255.f));
    }
  }
  Canvas cv{im};
  const float W = static_cast<float>(im.width), H = static_cast<float>(im.height);
  // 2. Colour panels and stripe bands.
  for (int i = 0; i < 10; ++i) {
    const int x0 = static_cast<int>(rng.uniform(0, W)), y0 = static_cast<int>(rng.uniform(0, H));
    const int w = static_cast<int>(rng.uniform(0.05, 0.3) * W), h = static_cast<int>(rng.uniform(0.03, 0.15) * H);
    std::uint8_t c[3];
    for (int k = 0; k < 3; ++k) c[k] = static_cast<std::uint8_t>(std::clamp(st.accent[k] + rng.uniform(-60, 60), 0.0, 255.0));
    cv.rect(x0, y0, x0 + w, y0 + h, c);
  }
  for (int i = 0; i < 4; ++i) {
    const float y = static_cast<float>(rng.uniform(0, H)), slope = static_cast<float>(rng.uniform(-0.3, 0.3));
    const float hw = static_cast<float>(rng.uniform(1.5, 5));
    cv.stroke(0, y, W, y + slope * W, hw, i % 2 ? st.ink : st.accent);
  }
  // 3. Logo discs with rings.
  for (int i = 0; i < 8; ++i) {
    const float cx = static_cast<float>(rng.uniform(0, W)), cy = static_cast<float>(rng.uniform(0, H));
    const float r = static_cast<float>(rng.uniform(0.02, 0.07)) * W;
    std::uint8_t c[3] = {static_cast<std::uint8_t>(rng.next() & 255), static_cast<std::uint8_t>(rng.next() & 255),
                         static_cast<std::uint8_t>(rng.next() & 255)};
    cv.disc(cx, cy, r, c);
    cv.disc(cx, cy, 0.55f * r, st.base);
    cv.disc(cx, cy, 0.25f * r, st.ink);
  }
  // 4. Text: lines of words of glyphs, in blocks scattered over the label.
  for (int block = 0; block < 14; ++block) {
    const float h = st.glyph_px * static_cast<float>(rng.uniform(0.7, 2.0));
    float y = static_cast<float>(rng.uniform(0, H - 4 * h));
    const float x_start = static_cast<float>(rng.uniform(0, 0.7 * W));
    const float x_end = std::min(W, x_start + static_cast<float>(rng.uniform(0.2, 0.6)) * W);
    const int lines = 2 + static_cast<int>(rng.next() % 5);
    const std::uint8_t* ink = block % 3 == 2 ? st.accent : st.ink;
    for (int l = 0; l < lines; ++l, y += 1.6f * h) {
      float x = x_start;
      while (x < x_end - h) {
        const int letters = 2 + static_cast<int>(rng.next() % 7);
        for (int g = 0; g < letters && x < x_end - h; ++g, x += 0.85f * h) glyph(cv, rng, x, y, h, ink);
        x += 0.8f * h;  // word gap
      }
    }
  }
  // 5. Fine print noise so even flat panels carry some texture.
  for (auto& p : im.pixels) {
    const int d = static_cast<int>(rng.next() % 17) - 8;
    p = static_cast<std::uint8_t>(std::clamp(p + d, 0, 255));
  }
  return im;
}

namespace {

img::Image8 blank(int size) {
  img::Image8 im;
  im.width = im.height = size;
  im.channels = 3;
  im.pixels.resize(static_cast<std::size_t>(size) * size * 3);
  return im;
}

void put(img::Image8& im, int x, int y, float r, float g, float b) {
  std::uint8_t* p = im.row(y) + 3 * x;
  p[0] = static_cast<std::uint8_t>(std::clamp(r, 0.f, 255.f));
  p[1] = static_cast<std::uint8_t>(std::clamp(g, 0.f, 255.f));
  p[2] = static_cast<std::uint8_t>(std::clamp(b, 0.f, 255.f));
}

}  // namespace

img::Image8 make_wood_texture(int size, std::uint64_t seed) {
  img::Image8 im = blank(size);
  SeededRng rng(seed);
  const ValueNoise warp(rng.next(), 4), grain(rng.next(), 64), knots(rng.next(), 8);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float u = (x + 0.5f) / size, v = (y + 0.5f) / size;
      // Rings: a sine across v, bent by low-frequency noise; fibres: fine noise along u.
      const float ring = 0.5f + 0.5f * std::sin(6.2831853f * (14 * v + 2.5f * warp.at(u, v) + 1.5f * knots.at(u, v)));
      const float k = 0.75f + 0.2f * ring + 0.12f * grain.at(u, std::fmod(v * 16, 1.0f));
      put(im, x, y, 170 * k, 115 * k, 70 * k);
    }
  return im;
}

img::Image8 make_tile_texture(int size, std::uint64_t seed) {
  img::Image8 im = blank(size);
  SeededRng rng(seed);
  const ValueNoise mottle(rng.next(), 16), speck(rng.next(), 128);
  const int grout = std::max(2, size / 64);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float u = (x + 0.5f) / size, v = (y + 0.5f) / size;
      const bool g = x < grout || y < grout;
      const float k = g ? 0.45f : 0.8f + 0.15f * mottle.at(u, v) + 0.1f * speck.at(u, v);
      put(im, x, y, 200 * k, 196 * k, 186 * k);
    }
  return im;
}

img::Image8 make_plaster_texture(int size, std::uint64_t seed) {
  img::Image8 im = blank(size);
  SeededRng rng(seed);
  const ValueNoise a(rng.next(), 8), b(rng.next(), 48);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float u = (x + 0.5f) / size, v = (y + 0.5f) / size;
      const float k = 0.8f + 0.12f * a.at(u, v) + 0.08f * b.at(u, v);
      put(im, x, y, 225 * k, 222 * k, 210 * k);
    }
  return im;
}

}  // namespace magpie::mesh
