// The visibility filter (model/visibility_filter.hpp) on the surfaces of real objects with
// known truth: the emulator's built-in can and the YCB banana as they stand on the desk,
// sampled from their meshes with 0.5 mm of noise, seen by the bench's 60 views on three rings
// at 0.3 m. 8 % of the points are moved 5 mm inside the surface (as a dense pair's wrong
// correspondences lie behind the surface the others find; the banana's model at 60 views had
// 8 % over 3 mm inside) and 4 % 5 mm out; the filter must take most of those and leave the
// surface (measured: can 18 % / 20 % of them kept, 96.6 % of the surface; banana 28 % / 41 %,
// 98.4 %).
#include <catch2/catch.hpp>

#include <memory_resource>
#include <random>
#include <vector>

#include "algo/model/visibility_filter.hpp"
#include "tests/support/test_data.hpp"
#include "tools/bench/rendered_model.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

struct Outcome {
  long surface = 0, inside = 0, outside = 0;              // points of each kind given
  long surface_kept = 0, inside_kept = 0, outside_kept = 0;
};

// Kind of a point, carried through the filter in its colour's red channel.
enum Kind : std::uint8_t { kSurface = 1, kInside = 2, kOutside = 3 };

Outcome run(const emu::StudioScene& S, bool enabled) {
  auto samples = mesh::sample_surface(S.meshes[0], 20000, 7, S.object_pose);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.0005);
  std::uniform_real_distribution<double> pick(0, 1);
  std::pmr::vector<pc::OrientedPoint> pts;
  Outcome o;
  for (pc::OrientedPoint q : samples) {
    const Vec3 n(q.nx, q.ny, q.nz);
    const double u = pick(rng);
    const Kind kind = u < 0.08 ? kInside : u < 0.12 ? kOutside : kSurface;
    const double off = (kind == kInside ? -0.005 : kind == kOutside ? 0.005 : 0.0) + noise(rng);
    const Vec3 x = Vec3(q.x, q.y, q.z) + off * n;
    q.x = static_cast<float>(x.x()), q.y = static_cast<float>(x.y()), q.z = static_cast<float>(x.z());
    q.r = kind;
    pts.push_back(q);
    (kind == kInside ? o.inside : kind == kOutside ? o.outside : o.surface) += 1;
  }
  rendered::CaptureSpec cs;
  cs.views = 60;
  std::vector<BaCamera> cams;
  for (const Pose3& cw : rendered::ring_capture(S.object_centre(), cs)) {
    BaCamera c;
    c.R = cw.linear().transpose();
    c.t = -c.R * cw.translation();
    cams.push_back(c);
  }
  const CameraModel& cam = emu::kEmulatorBoard.camera;
  VisibilityParams p;
  p.enabled = enabled;
  p.tol_m = 0.0025;
  p.chunk = 500;  // many units
  VisibilityFilter f(pts, cams, Intrinsics{cam.fx, cam.fy, cam.cx, cam.cy}, cam.width, cam.height, p,
                     std::pmr::get_default_resource());
  const Budget one_unit{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
  int steps = 0;
  while (f.step(one_unit) == StepState::running) ++steps;
  if (enabled) {
    CHECK(steps > 60);  // resumable: a unit a step
    CHECK(f.stats().views == 60);
    CHECK(f.stats().dropped == static_cast<long>(samples.size() - pts.size()));
  }
  for (const auto& q : pts) {
    if (q.r == kInside) ++o.inside_kept;
    else if (q.r == kOutside) ++o.outside_kept;
    else ++o.surface_kept;
  }
  return o;
}

void check_filter(const emu::StudioScene& S, const char* name) {
  const Outcome off = run(S, false);
  CHECK(off.inside_kept == off.inside);  // off: the model as it was
  const Outcome on = run(S, true);
  WARN(name << ": kept " << on.surface_kept << " of " << on.surface << " surface points, " << on.inside_kept << " of "
            << on.inside << " 5 mm inside, " << on.outside_kept << " of " << on.outside << " 5 mm outside");
  // Most of the points off the surface go, nearly all on it stay (the underside no view faces
  // is not judged).
  CHECK(on.inside_kept < 0.35 * on.inside);
  CHECK(on.outside_kept < 0.5 * on.outside);
  CHECK(on.surface_kept > 0.95 * on.surface);
}

}  // namespace

TEST_CASE("visibility filter: points inside and outside the built-in can leave it, its surface stays", "[model]") {
  auto scene = rendered::load_scene("builtin:can", 1);
  REQUIRE(scene.ok());
  check_filter(**scene, "built-in can");
}

TEST_CASE("visibility filter: points inside and outside the YCB banana leave it, its surface stays", "[model]") {
  const std::string rel = "ycb/011_banana";
  if (!test::data_exists(rel + "/textured.obj")) {
    WARN("SKIPPED: test data not found at " << test::data_path(rel));
    return;
  }
  auto scene = rendered::load_scene(test::data_path(rel), 1);
  REQUIRE(scene.ok());
  check_filter(**scene, "banana");
}
