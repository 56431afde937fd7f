// Desk segmentation's last pass: of what stands in the crop, only the parts an object on the desk
// can be. On points sampled from the built-in can's true mesh standing on a desk, with the junk
// the mission's models showed (a vertical sheet of wrong matches floating above the object).
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/surface_sampling.hpp"
#include "algo/model/desk_segment.hpp"
#include "algo/model/standing_parts.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

constexpr double kDeskZ = 0.45;
const Vec3 kObject(1.05, 0.0, kDeskZ + 0.05);

// Tags in the red channel say what each point is, so the test can count what survived.
enum Tag : std::uint8_t { can = 1, sheet = 2, desk = 3, stub = 4, flake = 5 };

struct Cloud {
  std::pmr::vector<pc::OrientedPoint> pts;
  long count(Tag t) const {
    long n = 0;
    for (const auto& q : pts) n += q.r == t;
    return n;
  }
};

pc::OrientedPoint tagged(const Vec3& x, Tag t) {
  pc::OrientedPoint q{};
  q.x = static_cast<float>(x.x());
  q.y = static_cast<float>(x.y());
  q.z = static_cast<float>(x.z());
  q.nz = 1;
  q.r = t;
  return q;
}

// The can (r 33 mm, 100 mm tall) on the desk at kObject's foot, 1 mm noise, no points on its
// underside; a 20 x 3 cm vertical sheet 7 cm above its top; a stub of another thing standing on
// the desk 10 cm beside it; a flake 12 mm off the can's side at mid height (a piece cut off by
// a coverage gap narrower than the link distance). Desk points around, when asked for.
Cloud scene(bool with_desk) {
  Cloud c;
  auto m = mesh::make_builtin("can", 1);
  REQUIRE(m.ok());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(kObject.x(), kObject.y(), kDeskZ);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.001);
  std::uniform_real_distribution<double> u01(0, 1);
  for (const auto& q : mesh::sample_surface(*m, 20000, 5, pose)) {
    if (q.z < kDeskZ + 0.002) continue;  // the desk hides the underside
    c.pts.push_back(tagged(Vec3(q.x + noise(rng), q.y + noise(rng), q.z + noise(rng)), Tag::can));
  }
  for (int i = 0; i < 700; ++i)
    c.pts.push_back(tagged(Vec3(kObject.x() - 0.1 + 0.2 * u01(rng), 0.036, kDeskZ + 0.17 + 0.03 * u01(rng)), Tag::sheet));
  for (int i = 0; i < 300; ++i)
    c.pts.push_back(tagged(Vec3(kObject.x() + 0.1 * u01(rng) * 0.2, 0.10 + 0.01 * u01(rng), kDeskZ + 0.005 + 0.02 * u01(rng)),
                           Tag::stub));
  for (int i = 0; i < 100; ++i)
    c.pts.push_back(tagged(Vec3(kObject.x(), -(0.045 + 0.005 * u01(rng)), kDeskZ + 0.05 + 0.01 * u01(rng)), Tag::flake));
  if (with_desk)
    for (int i = 0; i < 4000; ++i) {
      const Vec3 x(kObject.x() - 0.3 + 0.6 * u01(rng), -0.3 + 0.6 * u01(rng), kDeskZ + noise(rng));
      if (std::hypot(x.x() - kObject.x(), x.y()) > 0.04) c.pts.push_back(tagged(x, Tag::desk));
    }
  return c;
}

DeskFrame desk_under_object() {
  DeskFrame d;
  d.normal = Vec3::UnitZ();
  d.offset = -kDeskZ;
  d.foot = Vec3(kObject.x(), kObject.y(), kDeskZ);
  return d;
}

}  // namespace

TEST_CASE("standing parts: a sheet floating above a can goes, the can and what stands or hangs near it stay",
          "[model][segment]") {
  Cloud c = scene(false);
  const long can = c.count(Tag::can), stub = c.count(Tag::stub), flake = c.count(Tag::flake);
  REQUIRE(can > 15000);
  StandingParts parts(c.pts, desk_under_object(), StandingPartsParams{});
  while (parts.step(Budget::unlimited()) == StepState::running) {
  }
  c.pts.resize(parts.size());
  const StandingPartsStats& st = parts.stats();
  INFO(st.parts << " parts, " << st.kept_parts << " kept, " << st.removed << " points removed");
  CHECK(c.count(Tag::sheet) == 0);
  CHECK(c.count(Tag::can) == can);
  CHECK(c.count(Tag::stub) == stub);    // stands on the desk itself
  CHECK(c.count(Tag::flake) == flake);  // 12 mm off the can: the same part
  CHECK(st.removed == 700);
  CHECK(st.parts == 3);
  CHECK(st.kept_parts == 2);
}

TEST_CASE("standing parts: a part further off than the link distance and above the desk goes, cell 0 keeps all",
          "[model][segment]") {
  Cloud c = scene(false);
  // The flake moved to 4 cm off the can's side (beyond 2 cells of 1 cm), still in mid air.
  for (auto& q : c.pts)
    if (q.r == Tag::flake) q.y -= 0.03f;
  Cloud all = c;
  StandingParts parts(c.pts, desk_under_object(), StandingPartsParams{});
  while (parts.step(Budget::unlimited()) == StepState::running) {
  }
  c.pts.resize(parts.size());
  CHECK(c.count(Tag::flake) == 0);
  CHECK(c.count(Tag::sheet) == 0);
  CHECK(parts.stats().removed == 800);
  StandingPartsParams off;
  off.cell_m = 0;
  const std::size_t before = all.pts.size();
  StandingParts none(all.pts, desk_under_object(), off);
  CHECK(none.step(Budget::unlimited()) == StepState::done);
  CHECK(none.size() == before);
  CHECK(none.stats().removed == 0);
}

TEST_CASE("standing parts in bounded units: the one-shot result, and inside desk segmentation", "[model][segment]") {
  Cloud once = scene(false), chunked = once;
  StandingPartsParams p;
  p.chunk_points = 1000;
  p.chunk_cells = 64;
  StandingParts a(once.pts, desk_under_object(), p), b(chunked.pts, desk_under_object(), p);
  while (a.step(Budget::unlimited()) == StepState::running) {
  }
  int units = 1;
  while (!b.advance()) ++units;
  once.pts.resize(a.size());
  chunked.pts.resize(b.size());
  INFO(units << " units");
  CHECK(units > 2 * static_cast<int>(once.pts.size() / 1000));  // binning and compaction in chunks
  REQUIRE(chunked.pts.size() == once.pts.size());
  CHECK(std::memcmp(chunked.pts.data(), once.pts.data(), once.pts.size() * sizeof(pc::OrientedPoint)) == 0);

  // The whole segmentation with the desk: the plane is found, the desk and the sheet go.
  Cloud d = scene(true);
  const long can = d.count(Tag::can);
  DeskSegmentParams sp;
  sp.up = Vec3::UnitZ();
  Cloud kept_sheet = d;
  const DeskSegmentStats st = segment_on_desk(d.pts, kObject, sp);
  REQUIRE(st.plane_found);
  CHECK(d.count(Tag::desk) == 0);
  CHECK(d.count(Tag::sheet) == 0);
  CHECK(d.count(Tag::can) >= 0.97 * can);  // the lowest 4 mm go with the desk
  CHECK(st.parts.removed == 700);
  CHECK(st.kept == static_cast<long>(d.pts.size()));
  // Without the pass the sheet is kept (the premise).
  sp.parts.cell_m = 0;
  segment_on_desk(kept_sheet.pts, kObject, sp);
  CHECK(kept_sheet.count(Tag::sheet) == 700);
}
