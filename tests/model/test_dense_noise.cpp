// The NCC a dense window must reach, scaled by the correlation a true match can have under the
// camera's noise (DenseParams::noise_grey): two cameras 0.3 m from a plane, corners on a 2 cm
// grid (ordinary triangles), images with Gaussian noise of 1.4 grey levels (fixed seed), as the
// emulator's camera gives. On a faint texture (std dev about 2.5 grey levels) the fixed 0.85
// keeps no points; with the noise modelled over a third of the pixels match and their points
// still lie on the plane. On a plane with no texture at all (noise only, or smooth shading:
// its ramp is taken out of the window's texture, since NCC matches a ramp at every shift) the
// scaled threshold still keeps nothing.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory_resource>
#include <opencv2/core.hpp>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"
#include "tests/model/dense_pair_scene.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

const Intrinsics& kK = dense_scene::kSceneK;
constexpr double kNoise = 1.4;

double faint(double x, double y) {
  return 60 + 2.2 * std::sin(x * 900) * std::cos(y * 700) + 1.6 * std::sin((x + 2 * y) * 1300) +
         1.1 * std::cos((3 * x - y) * 2100);
}
double blank(double, double) { return 60; }
// Smooth shading over a blank face: locally a ramp of up to 3 grey levels per millimetre.
double shaded(double x, double y) { return 128 + 100 * std::sin(x * 30) + 60 * std::cos(y * 25); }


// The plane z = 0 seen by camera c, with the given texture and Gaussian noise from `rng`.
template <class Texture>
Frame render(const BaCamera& c, Texture tex, cv::RNG& rng) {
  Frame f;
  f.gray.create(480, 640, CV_8UC1);
  f.rgb.create(480, 640, CV_8UC3);
  const Vec3 o = camera_centre(c);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Vec3 d = c.R.transpose() * pixel_ray(kK, u, v);
      const Vec3 p = o - (o.z() / d.z()) * d;
      const double g = tex(p.x(), p.y()) + kNoise * rng.gaussian(1.0);
      const auto q = static_cast<std::uint8_t>(std::clamp(std::round(g), 0.0, 255.0));
      f.gray.at<std::uint8_t>(v, u) = q;
      f.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(q, q, q);
    }
  return f;
}

using Run = dense_scene::DenseRun;
using dense_scene::camera_at;

template <class Texture>
Run densify(Texture tex, const DenseParams& p) {
  cv::RNG rng(7);
  DensePairInput in;
  in.ca = camera_at(Vec3(0, -0.26, 0.15));
  in.cb = camera_at(Vec3(0.03, -0.258, 0.15));
  const Frame a = render(in.ca, tex, rng), b = render(in.cb, tex, rng);
  in.a = &a;
  in.b = &b;
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j) {
      const Vec3 X(0.02 * i, 0.02 * j, 0);
      dense_scene::add_corner(in, X);
    }
  return dense_scene::run_dense_pair(in, p);
}

DenseParams params(double noise_grey) {
  DenseParams p;
  p.min_texture = 2.0;
  p.noise_grey = noise_grey;
  return p;
}

}  // namespace

TEST_CASE("dense: the NCC threshold scaled by the noise keeps faint matching windows, not noise", "[model]") {
  SECTION("a faint texture: most pixels match once the noise is modelled, and lie on the plane") {
    const Run fixed = densify(faint, params(0));
    const Run scaled = densify(faint, params(kNoise));
    REQUIRE(scaled.st.pixels > 3000);
    CHECK(fixed.st.pixels == scaled.st.pixels);
    CHECK(scaled.st.accepted > 2 * fixed.st.accepted);
    CHECK(scaled.st.accepted > scaled.st.pixels / 3);  // the rest fall at the search edge or NCC
    int off_plane = 0;
    for (const auto& q : scaled.pts) off_plane += std::abs(q.z) > 0.0015;
    CHECK(off_plane < static_cast<int>(scaled.pts.size() / 50));
  }
  SECTION("no texture, only noise: nothing is matched") {
    const Run scaled = densify(blank, params(kNoise));
    REQUIRE(scaled.st.pixels > 3000);
    CHECK(scaled.st.rej_texture > scaled.st.pixels / 10);  // noise alone passes the 1.5 floor often
    CHECK(scaled.st.accepted < scaled.st.pixels / 100);
  }
  SECTION("smooth shading, no texture: the ramp is not texture, nothing is matched") {
    const Run scaled = densify(shaded, params(kNoise));
    REQUIRE(scaled.st.pixels > 3000);
    CHECK(scaled.st.rej_texture > scaled.st.pixels / 2);
    CHECK(scaled.st.accepted < scaled.st.pixels / 100);
  }
  SECTION("the threshold: min_ncc where the window is far above the noise, the floor where it is not") {
    DenseParams p = params(kNoise);
    p.min_ncc = 0.85;
    p.min_ncc_floor = 0.5;
    CHECK(required_ncc(p, 100.0 * 100.0) == Approx(0.85).epsilon(1e-3));
    CHECK(required_ncc(p, 9.0) == Approx(0.85 * (1 - kNoise * kNoise / 9.0)));
    CHECK(required_ncc(p, 2.0) == 0.5);
    CHECK(required_ncc(params(0), 2.0) == p.min_ncc);
  }
}
