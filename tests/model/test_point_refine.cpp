// Normal refinement after merging, on points sampled from a true mesh (the built-in can and
// box, as the emulator renders them) with 0.5 mm position noise and the normals a dense pair
// gives them: the true normal tilted by about 25 degrees at random, always on the camera side.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>

#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/surface_sampling.hpp"
#include "algo/model/point_refine.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

struct Noisy {
  std::pmr::vector<pc::OrientedPoint> pts;
  std::vector<Vec3> truth;  // true normal per point
};

Noisy noisy_samples(const char* object, std::size_t count, std::uint64_t seed) {
  auto m = mesh::make_builtin(object, 1);
  REQUIRE(m.ok());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> pos(0, 0.0005), tilt(0, 0.45);  // 0.45 rad ~ 26 deg
  Noisy out;
  for (const auto& q : mesh::sample_surface(*m, count, seed)) {
    const Vec3 n(q.nx, q.ny, q.nz);
    Vec3 t = n + Vec3(tilt(rng), tilt(rng), tilt(rng));
    if (t.dot(n) <= 0.05) t = n;  // still on the seen side
    pc::OrientedPoint p = q;
    p.x += static_cast<float>(pos(rng)), p.y += static_cast<float>(pos(rng)), p.z += static_cast<float>(pos(rng));
    const Vec3 tn = t.normalized();
    p.nx = static_cast<float>(tn.x()), p.ny = static_cast<float>(tn.y()), p.nz = static_cast<float>(tn.z());
    out.pts.push_back(p);
    out.truth.push_back(n);
  }
  return out;
}

double median_error_deg(const Noisy& s) {
  std::vector<double> e;
  for (std::size_t i = 0; i < s.pts.size(); ++i) {
    const Vec3 m(s.pts[i].nx, s.pts[i].ny, s.pts[i].nz);
    e.push_back(std::acos(std::clamp(m.normalized().dot(s.truth[i]), -1.0, 1.0)) * 180 / M_PI);
  }
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

}  // namespace

TEST_CASE("point refinement: normals of a noisy can and box come back to the true surface", "[model]") {
  for (const char* object : {"can", "box"}) {
    Noisy s = noisy_samples(object, 30000, 11);
    const double before = median_error_deg(s);
    PointRefineParams p;
    p.max_plane_dist = 0;  // keep every point: the truth is indexed like them
    PointRefiner r(s.pts, p, std::pmr::get_default_resource());
    // In small slices, as the firmware runs it: a budget that is always expired does one chunk.
    const Budget expired{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
    int steps = 0;
    while (r.step(expired) == StepState::running) ++steps;
    const double after = median_error_deg(s);
    INFO(object << ": median normal error " << before << " -> " << after << " deg, " << r.stats().refit << " of "
                << r.stats().points << " refit, " << r.stats().isolated << " isolated, " << steps << " slices");
    CHECK(before > 15.0);
    CHECK(after < 6.0);
    CHECK(steps >= 30000 / p.chunk - 1);
    CHECK(s.pts.size() == 30000u);  // nothing dropped by default
    // Every normal still on the side the cameras saw.
    long flipped = 0;
    for (std::size_t i = 0; i < s.pts.size(); ++i) flipped += Vec3(s.pts[i].nx, s.pts[i].ny, s.pts[i].nz).dot(s.truth[i]) < 0;
    CHECK(flipped < 0.01 * static_cast<double>(s.pts.size()));
  }
}

TEST_CASE("point refinement: isolated points are found and, when asked, dropped", "[model]") {
  Noisy s = noisy_samples("box", 20000, 5);
  // 50 strays 3 cm off the box, each alone.
  for (int k = 0; k < 50; ++k) {
    pc::OrientedPoint p{};
    p.x = 0.3f + 0.01f * static_cast<float>(k), p.y = 0.3f, p.z = 0.3f, p.nz = 1;
    s.pts.push_back(p);
  }
  PointRefineParams p;
  p.drop_isolated = true;
  p.max_plane_dist = 0;  // isolation alone
  PointRefiner r(s.pts, p, std::pmr::get_default_resource());
  REQUIRE(r.step(Budget::unlimited()) == StepState::done);
  INFO(r.stats().isolated << " isolated");
  CHECK(r.stats().isolated >= 50);
  CHECK(r.stats().isolated < 50 + 100);  // box points at 20000 over its faces are not alone
  CHECK(s.pts.size() == 20050u - static_cast<std::size_t>(r.stats().isolated));
  for (const auto& q : s.pts) CHECK(q.x < 0.29f);
}

TEST_CASE("point refinement in one-unit slices gives the one-call result, its index sorted and merged in chunks", "[model]") {
  // 30000 points: the cell index is sorted in 8192-entry runs and merged over two passes.
  Noisy s = noisy_samples("can", 30000, 3);
  std::pmr::vector<pc::OrientedPoint> once = s.pts, sliced = s.pts;
  PointRefineParams p;  // the firmware's: off-surface points dropped
  PointRefiner a(once, p, std::pmr::get_default_resource());
  REQUIRE(a.step(Budget::unlimited()) == StepState::done);
  PointRefiner b(sliced, p, std::pmr::get_default_resource());
  const Budget expired{[](const void*) -> std::uint64_t { return 1; }, nullptr, 0};
  int steps = 1;
  while (b.step(expired) == StepState::running) ++steps;
  INFO(a.stats().refit << " refit, " << a.stats().off_surface << " off surface, " << steps << " slices");
  CHECK(a.stats().refit > 20000);
  CHECK(b.stats().refit == a.stats().refit);
  CHECK(b.stats().isolated == a.stats().isolated);
  CHECK(b.stats().off_surface == a.stats().off_surface);
  REQUIRE(sliced.size() == once.size());
  CHECK(std::memcmp(sliced.data(), once.data(), once.size() * sizeof(pc::OrientedPoint)) == 0);
  // keys, runs and two merge passes of at most sort_chunk entries, the refit, the removal
  const int sort_units = 30000 / p.sort_chunk + 1;
  CHECK(steps >= 4 * sort_units + 30000 / p.chunk + sort_units - 1);
}

TEST_CASE("point refinement: sparse points are fitted over the wider neighbourhood", "[model]") {
  // A weakly textured surface matched sparsely (the banana): about 2 neighbours within 4 mm,
  // 9 within 8 mm. The 4 mm fit leaves most triangle normals as they were; the fallback fits them.
  auto run = [](double fallback, PointRefineStats& st) {
    Noisy s = noisy_samples("can", 1500, 21);
    PointRefineParams p;
    p.max_plane_dist = 0;
    p.fallback_radius = fallback;
    PointRefiner r(s.pts, p, std::pmr::get_default_resource());
    REQUIRE(r.step(Budget::unlimited()) == StepState::done);
    st = r.stats();
    return std::pair{median_error_deg(s), s.pts.size()};
  };
  PointRefineStats narrow, wide;
  const auto [off, n_off] = run(0, narrow);
  const auto [on, n_on] = run(0.008, wide);
  INFO("median normal error, 4 mm only " << off << " deg (" << narrow.refit << " refit), with 8 mm " << on << " deg ("
                                         << wide.refit << " refit, " << wide.refit_wide << " wide)");
  CHECK(narrow.refit_wide == 0);
  CHECK(off > 15.0);  // most points isolated at 4 mm: their tilted normals stay
  CHECK(wide.refit_wide > 750);
  CHECK(on < 10.0);
  CHECK(n_off == 1500u);
  CHECK(n_on == 1500u);
}
