#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "algo/core/json.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/image/png_io.hpp"
#include "algo/pointcloud/ply_io.hpp"
#include "boards/emulator/board_desc.hpp"
#include "firmware/cli.hpp"
#include "hal/board.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {
int run(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return cli::plan_main(emu::kEmulatorBoard, static_cast<int>(argv.size()), argv.data());
}
}  // namespace

TEST_CASE("magpie plan writes ranked grasps in the issue's JSON layout", "[grasp][cli]") {
  REQUIRE(emu::kEmulatorBoard.gripper.max_opening == Approx(0.085));
  const std::string dir = test::temp_dir("cli_plan");
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0, 0.4);
  const auto pts = grasp::sample_cylinder(0.033, 0.10, sp);
  REQUIRE(pc::write_ply(dir + "/can.ply", pts, pc::PlyFormat::binary_little_endian, false).ok());
  REQUIRE(run({"plan", "--model", dir + "/can.ply", "--out", dir + "/g.json", "--png", dir + "/g.png"}) == 0);
  auto doc = json::parse_file(dir + "/g.json");
  REQUIRE(doc.ok());
  CHECK(json::get_string(*doc, "frame").value() == "world");
  CHECK(json::get_string(*doc, "score_order").value() == "ascending");
  CHECK(json::get_number(*doc, "table_z").value() == Approx(pts[0].z).margin(0.1));
  CHECK(json::get_number(*doc, "time_ms").value() > 0);
  const json::Value* voxels = doc->find("voxels");
  REQUIRE(voxels);
  CHECK(json::get_number(*voxels, "A").value() > 100);
  const json::Value* grasps = doc->find("grasps");
  REQUIRE(grasps);
  REQUIRE(grasps->size() >= 1);
  const json::Value& g = grasps->items[0];
  double c[3], a[3], x[3], b[3], q[6];
  REQUIRE(json::get_numbers(g, "center", c, 3).ok());
  REQUIRE(json::get_numbers(g, "approach", a, 3).ok());
  REQUIRE(json::get_numbers(g, "closing", x, 3).ok());
  REQUIRE(json::get_numbers(g, "base_pose", b, 3).ok());
  REQUIRE(json::get_numbers(g, "joints", q, 6).ok());
  CHECK(json::get_number(g, "rank").value() == 1);
  CHECK(json::get_number(g, "width").value() == Approx(0.066).margin(0.006));
  CHECK(json::get_number(g, "score").value() ==
        Approx(json::get_number(g, "F1").value() + json::get_number(g, "F2").value() +
               json::get_number(g, "F3").value()));
  auto png = img::read_png(dir + "/g.png");
  REQUIRE(png.ok());
  CHECK(png->width == 960);
}

TEST_CASE("magpie plan: bad input is an error code, nothing graspable is an empty list", "[grasp][cli]") {
  const std::string dir = test::temp_dir("cli_plan_bad");
  CHECK(run({"plan", "--model", dir + "/missing.ply", "--out", dir + "/g.json"}) == 2);
  CHECK(run({"plan", "--out", dir + "/g.json"}) == 2);
  CHECK(run({"plan", "--model", dir + "/x.ply", "--out", dir + "/g.json", "--voxel", "abc"}) == 2);
  // No normals.
  std::vector<pc::OrientedPoint> bare(100);
  for (int i = 0; i < 100; ++i) bare[i].x = 0.001f * i;
  REQUIRE(pc::write_ply(dir + "/bare.ply", bare, pc::PlyFormat::ascii, false).ok());
  {
    // write_ply always writes normals: strip them by writing a header by hand.
    std::FILE* f = std::fopen((dir + "/nonormals.ply").c_str(), "wb");
    std::fputs("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
               "end_header\n0 0 0\n", f);
    std::fclose(f);
  }
  CHECK(run({"plan", "--model", dir + "/nonormals.ply", "--out", dir + "/g.json"}) == 2);
  // A 200 x 200 x 100 mm box: no side fits 85 mm.
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0, 0.4);
  REQUIRE(pc::write_ply(dir + "/wide.ply", grasp::sample_box(0.2, 0.2, 0.1, sp), pc::PlyFormat::ascii, false).ok());
  REQUIRE(run({"plan", "--model", dir + "/wide.ply", "--out", dir + "/w.json"}) == 0);
  auto doc = json::parse_file(dir + "/w.json");
  REQUIRE(doc.ok());
  CHECK(doc->find("grasps")->size() == 0);
  CHECK_FALSE(json::get_string(*doc, "reason").value().empty());
}
