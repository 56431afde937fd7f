// Two-camera scenes for the dense-pair tests: cameras 0.3 m out aimed at the origin as the
// capture plan aims them, corners projected into both views (the tracks a pair would share),
// and one densify_pair run over them.
#pragma once
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory_resource>
#include <opencv2/core.hpp>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"

namespace magpie::model::dense_scene {

inline const Intrinsics kSceneK{615.0, 615.0, 319.5, 239.5};

// Camera at `eye` looking at the origin (world z up, image y down).
inline BaCamera camera_at(const Vec3& eye) {
  const Vec3 z = (-eye).normalized();
  const Vec3 x = z.cross(Vec3::UnitZ()).normalized();
  const Vec3 y = z.cross(x);
  BaCamera c;
  c.R.row(0) = x.transpose();
  c.R.row(1) = y.transpose();
  c.R.row(2) = z.transpose();
  c.t = -c.R * eye;
  return c;
}

// X as a corner tracked in both views, when it projects into both.
inline void add_corner(DensePairInput& in, const Vec3& X) {
  Vec2 qa, qb;
  if (!project(kSceneK, in.ca.R, in.ca.t, X, qa) || !project(kSceneK, in.cb.R, in.cb.t, X, qb)) return;
  in.pa.emplace_back(static_cast<float>(qa.x()), static_cast<float>(qa.y()));
  in.pb.emplace_back(static_cast<float>(qb.x()), static_cast<float>(qb.y()));
  in.X.push_back(X);
}

// Whether (x, y) lies in the middle of its 2 cm grid cell, within `half` of a cell of the
// middle along both axes (0.25: the middle centimetre).
inline bool in_blank_square(double x, double y, double half = 0.25) {
  auto middle = [half](double v) {
    const double f = v / 0.02 - std::floor(v / 0.02);
    return std::abs(f - 0.5) < half;
  };
  return middle(x) && middle(y);
}
// A texture with a blank square in the middle of every 2 cm cell.
inline double patchy(double x, double y, double half = 0.25) {
  if (in_blank_square(x, y, half)) return 128;
  return 128 + 30 * std::sin(x * 900) * std::cos(y * 700) + 20 * std::sin((x + 2 * y) * 1300);
}

// What camera c sees: grey level grey(o, d) of the ray from its centre o along world
// direction d (any length) plus Gaussian noise of `noise` grey levels from `rng` (the colour
// image carries the same grey).
template <class Grey>
Frame render_view(const BaCamera& c, Grey grey, double noise, cv::RNG& rng) {
  Frame f;
  f.gray.create(480, 640, CV_8UC1);
  f.rgb.create(480, 640, CV_8UC3);
  const Vec3 o = camera_centre(c);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Vec3 d = c.R.transpose() * pixel_ray(kSceneK, u, v);
      const double g = grey(o, d) + noise * rng.gaussian(1.0);
      const auto q = static_cast<std::uint8_t>(std::clamp(std::round(g), 0.0, 255.0));
      f.gray.at<std::uint8_t>(v, u) = q;
      f.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(q, q, q);
    }
  return f;
}

// The plane z = 0 seen by camera c: grey level tex(x, y) plus noise.
template <class Texture>
Frame render_plane(const BaCamera& c, Texture tex, double noise, cv::RNG& rng) {
  return render_view(
      c,
      [&tex](const Vec3& o, const Vec3& d) {
        const Vec3 p = o - (o.z() / d.z()) * d;
        return tex(p.x(), p.y());
      },
      noise, rng);
}

// The plane pair: two cameras 0.26 m out and 0.15 m up, 3 cm apart (a close pair of the
// capture ring), and corners on a 2 cm grid over the plane (ordinary triangles).
inline void set_plane_cameras(DensePairInput& in) {
  in.ca = camera_at(Vec3(0, -0.26, 0.15));
  in.cb = camera_at(Vec3(0.03, -0.258, 0.15));
}
inline void add_plane_grid(DensePairInput& in) {
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j) add_corner(in, Vec3(0.02 * i, 0.02 * j, 0));
}

struct DenseRun {
  DenseStats st;
  std::vector<pc::OrientedPoint> pts;
};

inline DenseRun run_dense_pair(const DensePairInput& in, const DenseParams& p) {
  std::pmr::vector<pc::OrientedPoint> out;
  out.reserve(100000);
  DenseRun r;
  REQUIRE(densify_pair(in, kSceneK, p, out, r.st).ok());
  r.pts.assign(out.begin(), out.end());
  return r;
}

}  // namespace magpie::model::dense_scene

namespace magpie::model::dense_scene {

// The plane pair rendered with `tex` and noise (fixed seed) and densified with p; shift_b_px
// moves every corner's position in b along the image x axis (wrong correspondences).
template <class Texture>
DenseRun run_plane_pair(Texture tex, double noise, std::uint64_t seed, const DenseParams& p, float shift_b_px = 0) {
  cv::RNG rng(seed);
  DensePairInput in;
  set_plane_cameras(in);
  const Frame a = render_plane(in.ca, tex, noise, rng), b = render_plane(in.cb, tex, noise, rng);
  in.a = &a;
  in.b = &b;
  add_plane_grid(in);
  for (auto& q : in.pb) q.x += shift_b_px;
  return run_dense_pair(in, p);
}

}  // namespace magpie::model::dense_scene
