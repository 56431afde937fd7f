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

constexpr double kNoise = 1.4;

double faint(double x, double y) {
  return 60 + 2.2 * std::sin(x * 900) * std::cos(y * 700) + 1.6 * std::sin((x + 2 * y) * 1300) +
         1.1 * std::cos((3 * x - y) * 2100);
}
double blank(double, double) { return 60; }
// Smooth shading over a blank face: locally a ramp of up to 3 grey levels per millimetre.
double shaded(double x, double y) { return 128 + 100 * std::sin(x * 30) + 60 * std::cos(y * 25); }


using Run = dense_scene::DenseRun;

template <class Texture>
Run densify(Texture tex, const DenseParams& p) {
  return dense_scene::run_plane_pair(tex, kNoise, 7, p);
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
