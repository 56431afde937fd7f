// Plain pixels on the word of their triangle (DenseParams::vouch_share): two cameras 0.3 m from
// the plane z = 0, corners on a 2 cm grid, images with the emulator's noise (1.4 grey levels,
// fixed seed). A texture with a blank square in the middle of every grid cell (a quarter of the
// plane) leaves pixels too plain to match in every triangle; vouched, they are filled on the
// plane. Nothing is vouched where nothing could vouch: a blank plane between the same corners,
// or triangles whose corners are wrong (their textured pixels fail NCC), stay empty.
#include <catch2/catch.hpp>

#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"
#include "tests/model/dense_pair_scene.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

constexpr double kNoise = 1.4;

// The middle centimetre of every 2 cm grid cell blank (the corners are the grid's points).
using dense_scene::in_blank_square;
double patchy(double x, double y) { return dense_scene::patchy(x, y); }
double blank(double, double) { return 128; }

// The pair over the plane, vouching with the given share; shift_px moves the corners in b.
template <class Texture>
dense_scene::DenseRun densify(Texture tex, double vouch_share, float shift_px = 0) {
  DenseParams p;
  p.vouch_share = vouch_share;
  return dense_scene::run_plane_pair(tex, kNoise, 11, p, shift_px);
}

}  // namespace

TEST_CASE("dense: plain pixels of a photo-consistent triangle are filled on its plane", "[model]") {
  SECTION("blank squares in a texture: off, they stay empty; vouched, they are filled on the plane") {
    const auto off = densify(patchy, 0);
    const auto on = densify(patchy, 0.6);
    REQUIRE(off.st.pixels > 3000);
    CHECK(off.st.pixels == on.st.pixels);
    CHECK(off.st.rej_texture > off.st.pixels / 20);  // windows reaching texture leave about a third of each square plain
    CHECK(off.st.vouched == 0);
    CHECK(on.st.accepted == off.st.accepted);  // the matched pixels are the same
    CHECK(on.st.vouched > 8 * on.st.rej_texture / 10);
    int in_blank_off = 0, in_blank_on = 0, off_plane = 0;
    for (const auto& q : off.pts) in_blank_off += in_blank_square(q.x, q.y);
    for (const auto& q : on.pts) {
      in_blank_on += in_blank_square(q.x, q.y);
      off_plane += std::abs(q.z) > 0.0015;
      CHECK(std::abs(q.nz) > 0.99);  // the triangle's normal
    }
    CHECK(in_blank_on > in_blank_off + on.st.vouched / 2);
    CHECK(off_plane < static_cast<int>(on.pts.size() / 100));
  }
  SECTION("a blank plane between the same corners: nothing can vouch, nothing is filled") {
    const auto on = densify(blank, 0.6);
    REQUIRE(on.st.pixels > 3000);
    CHECK(on.st.rej_texture > on.st.pixels / 2);
    CHECK(on.st.vouched == 0);
  }
  SECTION("corners 6 px off in b: their triangles' textured pixels fail, so their plain ones stay empty") {
    const auto right = densify(patchy, 0.6);
    const auto wrong = densify(patchy, 0.6, 6.0f);
    REQUIRE(wrong.st.pixels > 3000);
    CHECK(wrong.st.accepted < right.st.accepted / 10);
    CHECK(wrong.st.vouched < right.st.vouched / 10);
  }
}
