// The planning job on the console: `plan start|status|export` on the emulator board with
// simulated time (no sleeps). A YCB object's oriented points stored as a binary PLY are planned
// in the background; the exported JSON must carry the same best grasp as the planner run
// directly on the same points. Bad input (missing file, corrupt PLY, busy slot, export before
// a plan) gets its error code and leaves the previous plan intact.
#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "algo/core/json.hpp"
#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/mesh/mesh.hpp"
#include "algo/pointcloud/ply_io.hpp"
#include "tests/firmware/fixture.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;

namespace {

// Soup-can points (as sample_mesh gives them, desk at z = 0.4) as binary PLY bytes.
std::vector<pc::OrientedPoint> can_points() {
  auto m = mesh::load_obj(test::data_path("ycb/005_tomato_soup_can/textured.obj"));
  REQUIRE(m.ok());
  grasp::SampleParams sp;
  sp.at = Vec3(0.8, 0.0, 0.4);
  sp.seed = 11;
  return grasp::sample_mesh(*m, sp);
}

std::string ply_bytes(const std::vector<pc::OrientedPoint>& pts) {
  const std::string path = test::temp_dir("plan-console") + "/can.ply";
  REQUIRE(pc::write_ply(path, pts, pc::PlyFormat::binary_little_endian, true).ok());
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Ticks (simulated time) until the planning job leaves the job slot.
void run_until_idle(test::Booted& b, int max_ticks = 200000) {
  for (int i = 0; i < max_ticks && b.fw.job_running(); ++i) b.fw.tick();
  REQUIRE_FALSE(b.fw.job_running());
}

double best_F_direct(const std::vector<pc::OrientedPoint>& pts) {
  const auto& d = emu::kEmulatorBoard;
  std::vector<unsigned char> mem(d.memory.arenas[3].bytes);
  Arena arena("planning", mem.data(), mem.size());
  grasp::PlanRequest req;
  req.voxel.voxel = d.voxel_size;
  float lo = pts[0].z;
  for (const auto& p : pts) lo = std::min(lo, p.z);
  req.voxel.table_z = lo;
  req.planner.manip_ref = grasp::reference_manipulability(d.arm);
  auto job = std::make_unique<grasp::PlanJob>();
  REQUIRE(job->start(pts, req, {&d.arm, &d.gripper, &d.base}, arena).ok());
  REQUIRE(job->step(Budget::unlimited()) == StepState::done);
  REQUIRE_FALSE(job->planner().grasps().empty());
  return job->planner().grasps()[0].F;
}

// A booted emulator firmware with the can's points stored as can.ply.
std::unique_ptr<test::Booted> booted_with_can(const char* storage, const std::vector<pc::OrientedPoint>& pts) {
  auto b = std::make_unique<test::Booted>(1, test::temp_dir(storage));
  std::string why;
  REQUIRE(b->boot(why));
  const std::string ply = ply_bytes(pts);
  REQUIRE(b->fw.board().storage().write_atomic("can.ply", ply.data(), ply.size()).ok());
  return b;
}

}  // namespace

TEST_CASE("plan start/status/export runs the planner as the background job", "[grasp][firmware]") {
  MAGPIE_REQUIRE_DATA("ycb/005_tomato_soup_can/textured.obj");
  const auto pts = can_points();
  auto booted = booted_with_can("plan-console-storage", pts);
  test::Booted& b = *booted;

  CHECK(test::final_line(b.send("plan status")).rfind("ok plan state=idle", 0) == 0);
  CHECK(test::final_line(b.send("plan export early.json")).rfind("error:5 ", 0) == 0);  // nothing planned yet

  // The slot is taken while it runs: a second start is refused. Both lines go in one console
  // read, so the second meets the slot before the job's first slice: the can's whole plan
  // fits in a few slices of simulated time, and a start a few ticks later may find it done.
  const std::string both = b.send("plan start can.ply\nplan start can.ply");
  INFO(both);
  REQUIRE(both.rfind("ok plan started can.ply points=", 0) == 0);
  CHECK(test::final_line(both).rfind("error:5 ", 0) == 0);
  run_until_idle(b);

  const std::string status = test::final_line(b.send("plan status"));
  INFO(status);
  CHECK(status.find("state=done") != std::string::npos);
  CHECK(status.find("cut=0") != std::string::npos);
  CHECK(status.find("grasps=0 ") == std::string::npos);

  REQUIRE(test::final_line(b.send("plan export can-grasps.json")).rfind("ok plan exported", 0) == 0);
  auto text = b.fw.board().storage().read("can-grasps.json");
  REQUIRE(text.ok());
  auto doc = json::parse(*text);
  REQUIRE(doc.ok());
  const json::Value* grasps = doc->find("grasps");
  REQUIRE(grasps != nullptr);
  REQUIRE(grasps->size() >= 1);
  const json::Value* score = grasps->items[0].find("score");
  REQUIRE(score != nullptr);
  // Deterministic: the console's plan and the planner run directly agree on the optimum.
  CHECK(score->number == Approx(best_F_direct(pts)).epsilon(1e-6));
  REQUIRE(doc->find("voxels") != nullptr);
  CHECK(doc->find("candidates")->number > 0);
}

TEST_CASE("plan start rejects a missing or corrupt file and keeps the previous plan", "[grasp][firmware]") {
  MAGPIE_REQUIRE_DATA("ycb/005_tomato_soup_can/textured.obj");
  const auto pts = can_points();
  auto booted = booted_with_can("plan-console-bad", pts);
  test::Booted& b = *booted;
  const std::string ply = ply_bytes(pts);
  REQUIRE(test::final_line(b.send("plan start can.ply")).rfind("ok ", 0) == 0);
  run_until_idle(b);
  const std::string before = test::final_line(b.send("plan status"));
  REQUIRE(before.find("state=done") != std::string::npos);

  CHECK(test::final_line(b.send("plan start nowhere.ply")).rfind("error:10 ", 0) == 0);
  // A header that promises more vertices than the file holds.
  const std::string cut = ply.substr(0, ply.size() / 2);
  REQUIRE(b.fw.board().storage().write_atomic("cut.ply", cut.data(), cut.size()).ok());
  CHECK(test::final_line(b.send("plan start cut.ply")).rfind("error:9 ", 0) == 0);
  const std::string junk = "this is not a ply file\n";
  REQUIRE(b.fw.board().storage().write_atomic("junk.ply", junk.data(), junk.size()).ok());
  CHECK(test::final_line(b.send("plan start junk.ply")).rfind("error:9 ", 0) == 0);
  CHECK(test::final_line(b.send("plan start can.ply -3")).rfind("error:4 ", 0) == 0);
  CHECK(test::final_line(b.send("plan start can.ply soon")).rfind("error:3 ", 0) == 0);
  CHECK(test::final_line(b.send("plan frobnicate")).rfind("error:3 ", 0) == 0);

  // None of that touched the finished plan: same status (time included), still exportable.
  CHECK(test::final_line(b.send("plan status")) == before);
  CHECK(test::final_line(b.send("plan export again.json")).rfind("ok plan exported", 0) == 0);
}

TEST_CASE("plan start with a deadline stops at it and says it was cut", "[grasp][firmware]") {
  MAGPIE_REQUIRE_DATA("ycb/005_tomato_soup_can/textured.obj");
  auto booted = booted_with_can("plan-console-deadline", can_points());
  test::Booted& b = *booted;
  // 1 ms of board time is less than one tick: the search is stopped after its first slice.
  REQUIRE(test::final_line(b.send("plan start can.ply 1")).rfind("ok ", 0) == 0);
  run_until_idle(b);
  const std::string status = test::final_line(b.send("plan status"));
  INFO(status);
  CHECK(status.find("state=done") != std::string::npos);
  CHECK(status.find("cut=1") != std::string::npos);
}
