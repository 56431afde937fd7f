// The object library: entries survive a reload, a cut-off write never loses earlier entries,
// a corrupt index falls back to its backup, and matching needs position AND appearance.
#include <catch2/catch.hpp>

#include <filesystem>

#include "firmware/object_library.hpp"
#include "hal/drivers/posix_storage.hpp"

using namespace magpie;
using fw::ObjectLibrary;

namespace {

std::string fresh_dir(const char* name) {
  const std::string d = std::string("test-tmp/") + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

std::vector<pc::OrientedPoint> cube_points(float size) {
  std::vector<pc::OrientedPoint> p;
  for (int i = 0; i < 100; ++i) {
    pc::OrientedPoint o;
    o.x = size * static_cast<float>(i % 10) / 9.0f;
    o.y = size * static_cast<float>(i / 10) / 9.0f;
    o.z = 0.5f;
    o.nz = 1;
    o.r = 200;
    o.has_color = true;
    p.push_back(o);
  }
  return p;
}

fw::Appearance look_of(std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  std::vector<std::uint8_t> img(64 * 64 * 3);
  for (std::size_t i = 0; i < img.size(); i += 3) img[i] = r, img[i + 1] = g, img[i + 2] = b;
  return fw::appearance_of(img.data(), 64, 64, 32, 32, 20);
}

grasp::Grasp a_grasp(double x) {
  grasp::Grasp g;
  g.center = Vec3(x, 0, 0.5);
  g.approach = Vec3(1, 0, 0);
  g.closing = Vec3(0, 1, 0);
  g.width = 0.06;
  g.F = 0.8;
  g.base = Pose2{x - 0.5, 0, 0};
  g.joints = {0.1, 0.2, -0.3, 0.4, 0.5, 0.6};
  return g;
}

}  // namespace

TEST_CASE("library: store, reload, load model and grasps, forget", "[library]") {
  hal::PosixStorage st(fresh_dir("lib-basic"));
  ObjectLibrary lib;
  REQUIRE(lib.load(st).ok());
  CHECK(lib.count() == 0);
  const auto pts = cube_points(0.06f);
  const grasp::Grasp gs[] = {a_grasp(1.0), a_grasp(1.01)};
  auto e = lib.store(st, Vec3(1, 0, 0.5), look_of(200, 30, 30), pts, gs, 12345678);
  REQUIRE(e.ok());
  CHECK(std::string((*e)->id) == "obj1");
  CHECK((*e)->dims.x() == Approx(0.06).margin(1e-6));

  ObjectLibrary again;
  REQUIRE(again.load(st).ok());
  REQUIRE(again.count() == 1);
  const fw::LibraryEntry& r = again.at(0);
  CHECK(r.stored_us == 12345678u);
  auto cloud = again.load_model(st, r);
  REQUIRE(cloud.ok());
  CHECK(cloud->points.size() == pts.size());
  CHECK(cloud->points[99].x == Approx(pts[99].x));
  auto g = again.load_grasps(st, r);
  REQUIRE(g.ok());
  REQUIRE(g->size() == 2);
  CHECK((*g)[1].center.x() == Approx(1.01));
  CHECK((*g)[0].joints[5] == Approx(0.6));
  CHECK((*g)[0].base.x == Approx(0.5));

  REQUIRE(again.forget(st, "obj1").ok());
  CHECK(again.count() == 0);
  CHECK_FALSE(st.exists("lib-obj1.ply"));
  CHECK(again.forget(st, "obj1").code() == Err::not_found);
}

TEST_CASE("library: the mass the grasps were planned for and each grasp's rating survive a reload", "[library]") {
  // After a re-plan for the mass weighed in the hand, the entry keeps that mass and the grasps'
  // ratings (Grasp::hold_mass), so a mission reusing it weighs against them.
  hal::PosixStorage st(fresh_dir("lib-mass"));
  ObjectLibrary lib;
  REQUIRE(lib.load(st).ok());
  const auto pts = cube_points(0.06f);
  grasp::Grasp gs[] = {a_grasp(1.0), a_grasp(1.01)};
  gs[0].hold_mass = 0.9375;
  gs[1].hold_mass = 1.25;
  REQUIRE(lib.store(st, Vec3(1, 0, 0.5), look_of(200, 30, 30), pts, gs, 1, 0.8125, true).ok());
  REQUIRE(lib.store(st, Vec3(2, 0, 0.5), look_of(30, 200, 30), pts, gs, 2, 0.5, false).ok());
  ObjectLibrary again;
  REQUIRE(again.load(st).ok());
  REQUIRE(again.count() == 2);
  CHECK(again.at(0).mass == 0.8125);
  CHECK(again.at(0).weighed);
  CHECK(again.at(1).mass == 0.5);
  CHECK_FALSE(again.at(1).weighed);
  auto g = again.load_grasps(st, again.at(0));
  REQUIRE(g.ok());
  REQUIRE(g->size() == 2);
  CHECK((*g)[0].hold_mass == 0.9375);
  CHECK((*g)[1].hold_mass == 1.25);
  // Files written before the mass was kept: unknown (0), not an error.
  auto old = fw::parse_grasps_json(R"({"grasps": [{"center": [1, 0, 0.5], "approach": [1, 0, 0], "closing": [0, 1, 0],
      "width": 0.06, "base_pose": [0.5, 0, 0], "joints": [0, 0, 0, 0, 0, 0]}]})");
  REQUIRE(old.ok());
  REQUIRE(old->size() == 1);
  CHECK((*old)[0].hold_mass == 0);
  CHECK(fw::parse_grasps_json(R"({"grasps": [{"center": [1, 0, 0.5], "approach": [1, 0, 0], "closing": [0, 1, 0],
      "width": 0.06, "base_pose": [0.5, 0, 0], "joints": [0, 0, 0, 0, 0, 0], "hold_mass": -1}]})")
            .error()
            .code == Err::corrupt_data);
}

TEST_CASE("library: matching needs the same place and the same look", "[library]") {
  hal::PosixStorage st(fresh_dir("lib-match"));
  ObjectLibrary lib;
  REQUIRE(lib.load(st).ok());
  const auto pts = cube_points(0.06f);
  const grasp::Grasp gs[] = {a_grasp(1.0)};
  REQUIRE(lib.store(st, Vec3(1, 0, 0.5), look_of(200, 30, 30), pts, gs, 1).ok());
  double sim = 0;
  CHECK(lib.match(Vec3(1.02, 0, 0.5), look_of(200, 30, 30), &sim) != nullptr);
  CHECK(sim > 0.99);
  CHECK(lib.match(Vec3(1.3, 0, 0.5), look_of(200, 30, 30), &sim) == nullptr);  // moved away
  CHECK(lib.match(Vec3(1.0, 0, 0.5), look_of(30, 30, 200), &sim) == nullptr);  // blue, not red
}

TEST_CASE("library: a cut-off write keeps every earlier entry", "[library]") {
  hal::PosixStorage st(fresh_dir("lib-cutoff"));
  ObjectLibrary lib;
  REQUIRE(lib.load(st).ok());
  const auto pts = cube_points(0.06f);
  const grasp::Grasp gs[] = {a_grasp(1.0)};
  REQUIRE(lib.store(st, Vec3(1, 0, 0.5), look_of(200, 30, 30), pts, gs, 1).ok());
  REQUIRE(lib.store(st, Vec3(2, 0, 0.5), look_of(30, 200, 30), pts, gs, 2).ok());
  // Every later write stops after 100 bytes, as a power cut would.
  for (long cut : {0L, 100L, 2000L}) {
    st.set_cutoff(cut);
    auto e = lib.store(st, Vec3(3, 0, 0.5), look_of(30, 30, 200), pts, gs, 3);
    CHECK_FALSE(e.ok());
    CHECK(e.error().code == Err::io);
    CHECK(lib.count() == 2);
  }
  st.set_cutoff(-1);
  ObjectLibrary after;
  REQUIRE(after.load(st).ok());
  REQUIRE(after.count() == 2);
  CHECK(std::string(after.at(1).id) == "obj2");
  CHECK(after.load_model(st, after.at(0)).ok());
  CHECK(after.load_grasps(st, after.at(1)).ok());
}

TEST_CASE("library: a corrupt index falls back to the backup, both corrupt is a named error", "[library]") {
  hal::PosixStorage st(fresh_dir("lib-corrupt"));
  ObjectLibrary lib;
  REQUIRE(lib.load(st).ok());
  const auto pts = cube_points(0.06f);
  const grasp::Grasp gs[] = {a_grasp(1.0)};
  REQUIRE(lib.store(st, Vec3(1, 0, 0.5), look_of(200, 30, 30), pts, gs, 1).ok());
  REQUIRE(lib.store(st, Vec3(2, 0, 0.5), look_of(30, 200, 30), pts, gs, 2).ok());
  const char garbage[] = "{\"version\": 1, \"entries\": [{\"id\": ";
  REQUIRE(st.write_atomic("library.json", garbage, sizeof garbage - 1).ok());
  ObjectLibrary after;
  REQUIRE(after.load(st).ok());
  CHECK(after.count() == 1);  // the backup holds the index before the last store
  CHECK(std::string(after.note()).find("library.bak.json") != std::string::npos);
  REQUIRE(st.write_atomic("library.bak.json", garbage, sizeof garbage - 1).ok());
  ObjectLibrary none;
  const Status s = none.load(st);
  CHECK(s.code() == Err::corrupt_data);
  CHECK(std::string(s.message()).find("library") != std::string::npos);
  CHECK(none.count() == 0);
  // A model file that does not match its index entry is caught, not used.
  REQUIRE(st.write_atomic("lib-obj1.ply", "ply\n", 4).ok());
  CHECK_FALSE(after.load_model(st, after.at(0)).ok());
}
