// The pick-and-carry mission end to end on the emulator board: the firmware is told only
// where the object stands; success is judged from the emulator's TRUE world (the person holds
// the object), never from the firmware's own report.
#include <algorithm>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

#include <fstream>

#include "algo/pointcloud/ply_io.hpp"
#include "tests/firmware/fixture.hpp"
#include "tests/support/test_data.hpp"

using magpie::test::Booted;
using magpie::test::final_line;

namespace {

constexpr const char* kStart = "mission start 1.05 0 0.525";  // the default scene's box
constexpr int kMissionTicks = 400000;                          // 2000 s of board time at most

std::string fresh_storage(const char* name) {
  const std::string d = std::string("test-tmp/") + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Control tasks that missed runs while the mission's background work was going on: each must
// have run at its full rate over the ticks so far. (Measured task times are wall-clock figures
// of a shared host: they are printed here and judged by the benchmarks, not by this test.)
std::uint32_t starved_control_tasks(Booted& b) {
  std::uint32_t n = 0;
  const std::uint64_t ticks = b.fw.scheduler().ticks();
  const std::uint32_t tick_hz = 1000000u / b.fw.scheduler().tick_us();
  for (std::size_t i = 0; i < b.fw.scheduler().tasks().size(); ++i) {
    const auto& t = b.fw.scheduler().tasks()[i];
    const auto& st = b.fw.scheduler().stats(i);
    UNSCOPED_INFO("task " << t.name << " budget " << t.budget_us << " max " << st.max_us << " overruns " << st.overruns
                          << " runs " << st.runs);
    const std::string name = t.name;
    const bool control = name == "watchdog" || name == "servo" || name == "gripper" || name == "odometry";
    if (control && st.runs + 1 < ticks * t.rate_hz / tick_hz) ++n;
  }
  return n;
}

// The default scene with its box replaced by `mesh` (a path or builtin:NAME) of `density`.
void load_scene_with(Booted& b, const std::string& mesh, const char* density_kg_m3, const char* dir) {
  // The reply's JSON lines (event lines starting with '#' may come before them).
  std::string scene = b.send("scene show");
  REQUIRE(scene.find("{\n") != std::string::npos);
  scene = scene.substr(scene.find("{\n"));
  scene = scene.substr(0, scene.rfind("\nok ") + 1);
  const std::string box = "\"builtin:box\"", density = "\"density\": 600";
  REQUIRE(scene.find(box) != std::string::npos);
  REQUIRE(scene.find(density) != std::string::npos);
  scene.replace(scene.find(box), box.size(), "\"" + mesh + "\"");
  scene.replace(scene.find(density), density.size(), std::string("\"density\": ") + density_kg_m3);
  const std::string file = magpie::test::temp_dir(dir) + "/scene.json";
  std::ofstream(file) << scene;
  const std::string loaded = b.send("scene load " + file);
  INFO(loaded);
  REQUIRE(final_line(loaded).rfind("ok scene loaded", 0) == 0);
}

// The default scene with its box replaced by a YCB mesh (density 1000: household goods).
void load_ycb_scene(Booted& b, const std::string& rel, const char* dir) {
  load_scene_with(b, magpie::test::data_path(rel), "1000", dir);
}

// The mass the mission weighed last (`mission weigh`), -1 when it gave none.
double weighed_mass(Booted& b) {
  const std::string w = final_line(b.send("mission weigh"));
  INFO(w);
  const std::size_t at = w.find(" mass=");
  if (w.rfind("ok weigh", 0) != 0 || at == std::string::npos) return -1;
  return std::atof(w.c_str() + at + std::strlen(" mass="));
}

}  // namespace

TEST_CASE("emulator camera: a frame's noise follows its sequence number, not the board time", "[mission]") {
  // Host load moves the board time at which a frame is taken; the pixels must not move with it.
  Booted a(5, fresh_storage("camera-seq-a")), b(5, fresh_storage("camera-seq-b"));
  std::string why;
  REQUIRE(a.boot(why));
  REQUIRE(b.boot(why));
  for (int i = 0; i < 40; ++i) a.fw.tick();
  for (int i = 0; i < 333; ++i) b.fw.tick();
  REQUIRE(a.board.clock().now_us() != b.board.clock().now_us());
  auto fa = a.board.camera().capture();
  REQUIRE(fa.ok());
  const std::size_t n = static_cast<std::size_t>(fa->width) * fa->height * 3;
  const std::vector<std::uint8_t> first(fa->rgb, fa->rgb + n);
  auto fb = b.board.camera().capture();
  REQUIRE(fb.ok());
  CHECK_FALSE(fa->blank);
  CHECK(fa->seq == fb->seq);
  CHECK(std::memcmp(first.data(), fb->rgb, n) == 0);
  // The next frame of the same still view draws new noise.
  auto again = a.board.camera().capture();
  REQUIRE(again.ok());
  CHECK(std::memcmp(first.data(), again->rgb, n) != 0);
}

TEST_CASE("mission: pick-and-carry on the default scene, then the library is reused", "[mission]") {
  Booted b(1, fresh_storage("mission-ok"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("tasks reset");
  b.port.take_output();
  // No mission yet: nothing to export; while one runs, its model is not read.
  CHECK(final_line(b.send("mission export model.ply")).rfind("error:", 0) == 0);
  CHECK(final_line(b.send(kStart)).rfind("ok mission started", 0) == 0);
  CHECK(final_line(b.send("mission export model.ply")).find("a mission is running") != std::string::npos);
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  // The model it grasped from, exported: a PLY the planner's reader takes, on the box.
  const std::string exported = final_line(b.send("mission export model.ply"));
  CHECK(exported.rfind("ok mission exported", 0) == 0);
  auto cloud = magpie::pc::read_ply("test-tmp/mission-ok/model.ply");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->points.size() > 2000);
  CHECK(exported.find(" " + std::to_string(cloud->points.size()) + " model points") != std::string::npos);
  std::size_t near_box = 0;
  for (const auto& p : cloud->points)
    near_box += std::hypot(p.x - 1.05, p.y) < 0.12 && p.z > 0.45 && p.z < 0.62;
  CHECK(near_box >= cloud->points.size() * 99 / 100);
  // An export never overwrites the object library's files, nor leaves storage.
  const auto index = b.board.storage().read("library.json");
  REQUIRE(index.ok());
  for (const char* bad : {"mission export library.json", "mission export lib-obj1.ply", "mission export ../model.ply"})
    CHECK(final_line(b.send(bad)).rfind("error:3 ", 0) == 0);
  CHECK(*b.board.storage().read("library.json") == *index);
  // The truth: the person holds the object.
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  // Modeling and planning ran as background work: every control task kept its rate.
  CHECK(starved_control_tasks(b) == 0);
  CHECK(b.fw.scheduler().job_us() > 0);
  CHECK(out.find("# mission model frames=") != std::string::npos);
  CHECK(out.find("# mission plan voxels=") != std::string::npos);
  CHECK(b.fw.mission().state_seconds(magpie::fw::MissionState::model) > 0);
  CHECK(b.fw.mission().library().count() == 1);
  // It weighed the box in the hand from the joint torques: within 10 % of the TRUE mass.
  CHECK(out.find("# mission weigh mass=") != std::string::npos);
  const double weighed = weighed_mass(b), truth = b.board.world().object_mass();
  INFO("weighed " << weighed << " kg, true " << truth << " kg");
  CHECK(std::abs(weighed - truth) < 0.10 * truth);
  // Lifted at the gripper's full force until weighed, then relaxed: the box weighs about what its
  // model does (30 N in proportion), and the emulator judged the carry at that squeeze.
  const double full = b.board.desc().gripper.max_force;
  CHECK(out.find("# mission weigh within what the grasp holds, squeezing at 3") != std::string::npos);
  CHECK(b.board.world().last_verdict().friction_capacity < 2 * magpie::emu::kDefaultMu * full * 0.9);

  // Same object, same place again: the library entry is found and modeling is skipped.
  // Reloading rebuilds the renderer's assets in the console task (an overrun it reports).
  CHECK(b.send("scene load default").find("ok scene loaded") != std::string::npos);
  CHECK(final_line(b.send(kStart)).rfind("ok mission started", 0) == 0);
  const std::string again = b.send("mission wait 1800", kMissionTicks);
  INFO(again);
  CHECK(final_line(again).rfind("ok mission state=done", 0) == 0);
  CHECK(again.find("# mission library hit obj1") != std::string::npos);
  CHECK(again.find("# mission model ") == std::string::npos);
  CHECK(b.fw.mission().reused_library());
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
}

TEST_CASE("mission: the same seed gives the same mission, line for line, whatever the host's speed", "[mission]") {
  // The emulator's counted stopwatch makes each background slice do the same work, so the
  // simulated time the model is done at, and everything after it, cannot drift with load.
  std::string transcript[2];
  for (int run = 0; run < 2; ++run) {
    Booted b(1, fresh_storage(run == 0 ? "mission-repeat-a" : "mission-repeat-b"));
    std::string why;
    REQUIRE(b.boot(why));
    REQUIRE(b.board.sim_clock().stopwatch() == magpie::emu::Stopwatch::counted);
    b.send(kStart);
    transcript[run] = b.send("mission wait 1800", kMissionTicks) + b.send("tasks");
    INFO(transcript[run]);
    REQUIRE(final_line(b.send("mission status")).find("state=done") != std::string::npos);
  }
  CHECK(transcript[0] == transcript[1]);
}

TEST_CASE("mission: pick-and-carry succeeds on the default scene whatever the noise seed", "[mission]") {
  // Camera noise, encoder noise and odometry differ per seed; each run is judged by the
  // emulator's true world (the person holds the box), never by the mission's own report.
  // Seed 8's model (45 stop-and-shoot frames) held a wrong 5 mm sheet off the box's side:
  // planned on it without desk segmentation, the normal refit and the layer check, the seat
  // tilted and the box slipped out during the carry.
  for (std::uint64_t seed : {2, 3, 4, 5, 6, 8}) {
    // Storage of its own: a library entry left by the seed before would skip the modeling.
    Booted b(seed, fresh_storage(("mission-seed-" + std::to_string(seed)).c_str()));
    std::string why;
    REQUIRE(b.boot(why));
    b.send(kStart);
    const std::string out = b.send("mission wait 1800", kMissionTicks);
    INFO("seed " << seed << "\n" << out);
    CHECK(out.find("# mission model frames=") != std::string::npos);
    CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
    CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  }
}

TEST_CASE("mission: the arm over the CiA 402 drives weighs the box from its drives' torque actual within 10 % of the true mass",
          "[mission][can]") {
  // The joints are CAN drives: torque actual (per mille of rated torque) in TPDO3 while the arm
  // stands still, rated torque read by SDO at start-up. The weight is judged against the TRUE mass.
  Booted b(1, fresh_storage("mission-can"), true);
  std::string why;
  REQUIRE(b.boot(why));
  REQUIRE(b.board.arm_over_can());
  b.send(kStart);
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  CHECK(out.find("# mission weigh skipped") == std::string::npos);
  CHECK(out.find("(no joint torque)") == std::string::npos);  // no drive's torque failed
  REQUIRE(out.find("# mission weigh mass=") != std::string::npos);
  const double weighed = weighed_mass(b), truth = b.board.world().object_mass();
  INFO("weighed " << weighed << " kg, true " << truth << " kg");
  CHECK(std::abs(weighed - truth) < 0.10 * truth);
  // The arm's own weight was fitted on the capture's still viewpoints, from the drives too.
  CHECK(b.fw.mission().weighing().fit_postures >= 100);
  const auto* m = b.fw.board().drive_master(0);
  REQUIRE(m != nullptr);
  CHECK(m->bad_frames() == 0);
  CHECK(m->tx_dropped() == 0);
  for (int i = 0; i < m->count(); ++i) {
    CHECK(m->drive(i).torque_readings > 1000);
    CHECK(m->drive(i).torque_dropped == 0);
  }
}

TEST_CASE("mission: with the arm, the gripper and the wheels all over their CiA 402 drives the box reaches the person",
          "[mission][can]") {
  // Two buses: the arm's joints on one, the gripper and both wheels on the base's. The base
  // drives on its wheel drives' set-points and odometry, the jaws squeeze at the force limit
  // written to their drive and the grasp is judged by its force actual. Success is the TRUE world's.
  Booted b(Booted::all_can(1, fresh_storage("mission-all-can")));
  std::string why;
  REQUIRE(b.boot(why));
  REQUIRE(b.board.arm_over_can());
  REQUIRE(b.board.gripper_over_can());
  REQUIRE(b.board.wheels_over_can());
  b.send(kStart);
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  CHECK(out.find("# alarm") == std::string::npos);
  CHECK(out.find("# mission verify held") != std::string::npos);
  REQUIRE(out.find("# mission weigh mass=") != std::string::npos);
  const double weighed = weighed_mass(b), truth = b.board.world().object_mass();
  CHECK(std::abs(weighed - truth) < 0.10 * truth);
  // The base's odometry, integrated from the wheel drives' counts, against the TRUE pose.
  const magpie::Pose2 seen = b.fw.board().wheels().odometry().pose, real = b.board.emu_wheels().true_pose();
  INFO("odometry " << seen.x << "," << seen.y << " true " << real.x << "," << real.y);
  CHECK(std::hypot(seen.x - real.x, seen.y - real.y) < 0.05);
  for (int bus = 0; bus < 2; ++bus) {
    const auto* m = b.fw.board().drive_master(bus);
    REQUIRE(m != nullptr);
    CHECK(m->bad_frames() == 0);
    CHECK(m->tx_dropped() == 0);
    CHECK(m->first_fault() == -1);
  }
  const auto* base = b.fw.board().drive_master(1);
  CHECK(base->drive(0).torque_readings > 1000);  // the gripper's force actual flowed
  CHECK(base->drive(0).sdo_aborts == 0);
  CHECK(b.board.can_drives(1).servo_of(8)->rpdos > 10000);
}

TEST_CASE("mission: a CAN drive's torque actual going out of range during the weighing gives no weight, not a wrong one",
          "[mission][can]") {
  Booted b(1, fresh_storage("mission-can-torque"), true);
  std::string why;
  REQUIRE(b.boot(why));
  b.send(kStart);
  std::string out;
  int ticks = 0;
  while (b.fw.mission().state() != magpie::fw::MissionState::weigh && ticks < kMissionTicks) {
    b.fw.tick();
    ++ticks;
  }
  REQUIRE(b.fw.mission().state() == magpie::fw::MissionState::weigh);
  // 0.2 s into the still before the lift (its torques averaged from 0.1 to 0.5 s): joint 2's
  // torque actual reads beyond its drive's max torque from then on.
  for (int i = 0; i < 40; ++i) b.fw.tick();
  b.board.set_torque_fault_node(2);
  out = b.port.take_output() + b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(out.find("# event drive node 2 (joint2) torque actual 32767 per mille is beyond its max torque 3000") !=
        std::string::npos);
  CHECK(out.find("# mission weigh failed: joint torque in ") != std::string::npos);
  CHECK(out.find(" readings on the desk (the mass is not checked, carrying on as planned)") != std::string::npos);
  CHECK(out.find("# mission weigh mass=") == std::string::npos);  // no weight rather than a wrong one
  CHECK_FALSE(b.fw.mission().weighing().measured);
  CHECK(weighed_mass(b) < 0);
  // The mission goes on as planned: the drive still moves its joint.
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
}

TEST_CASE("mission: a can whose narrow side faces the robot is grasped across its depth, seen from the far side too",
          "[mission]") {
  // The potted meat can stands with its 5 cm depth along the line from the robot: the faces
  // a grasp closes on are the near and the far one. From the near standoff alone the far face
  // is never seen and no grasp fits; the second capture leg, from beyond the desk, sees it.
  const std::string rel = "ycb/010_potted_meat_can/textured.obj";
  MAGPIE_REQUIRE_DATA(rel);
  Booted b(1, fresh_storage("mission-far-side"));
  std::string why;
  REQUIRE(b.boot(why));
  load_ycb_scene(b, rel, "mission-far-side");
  // The true can where it stands, for judging the model below.
  const auto& world = b.board.world();
  Eigen::AlignedBox3d truth;
  for (const auto& v : world.object_mesh().vertices) truth.extend(world.object_pose() * v.cast<double>());
  b.send(kStart);
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(out.find("far=yes") != std::string::npos);
  CHECK(out.find("# mission capture leg=1 frames=") != std::string::npos);
  CHECK(out.find(" floating=") != std::string::npos);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  // The model it planned from holds nothing floating above the can: every point within 1.5 cm
  // of the true can's box (with the standing-parts pass off, 11 points of a sheet of wrong
  // matches stood 8 cm above its top and went into the planner's volumetric fill; the streamed
  // capture's model has one point of 23345 at 10.1 mm, a noisy edge point).
  REQUIRE(final_line(b.send("mission export model.ply")).rfind("ok mission exported", 0) == 0);
  auto cloud = magpie::pc::read_ply("test-tmp/mission-far-side/model.ply");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->points.size() > 2000);
  Eigen::AlignedBox3d near = truth;
  near.min() -= Eigen::Vector3d::Constant(0.015);
  near.max() += Eigen::Vector3d::Constant(0.015);
  std::size_t outside = 0;
  double farthest = 0;  // beyond the true can's box [m]
  for (const auto& p : cloud->points) {
    const Eigen::Vector3d x(p.x, p.y, p.z);
    outside += !near.contains(x);
    farthest = std::max(farthest, truth.exteriorDistance(x));
  }
  INFO("true can z " << truth.min().z() << " .. " << truth.max().z() << "; " << outside << " of "
                     << cloud->points.size() << " model points beyond 1.5 cm of it, the farthest " << farthest * 1000
                     << " mm");
  CHECK(outside == 0);
}

namespace {

// A YCB object alone on the default scene's desk (everything else is the default scene's),
// the mission told where it stands; the emulator's true world judges. The mesh must exist
// (ycb_delivered skips loudly when it does not).
std::string ycb_mission(Booted& b, const std::string& rel, const char* tag, const char* start) {
  const std::string file = magpie::test::temp_dir(tag) + "/scene.json";
  std::ofstream(file) << "{\"name\":\"" << tag << "\",\"object\":{\"mesh\":\"" << magpie::test::data_path(rel)
                      << "\",\"x\":-0.15,\"y\":0}}\n";
  const std::string loaded = b.send("scene load " + file);
  INFO(loaded);
  REQUIRE(final_line(loaded).rfind("ok scene loaded", 0) == 0);
  b.send(start);
  return b.send("mission wait 1800", kMissionTicks);
}

// That mission on a fresh board (seed 1): done and the object with the person; more(b, out)
// checks the rest. Skips loudly when the mesh is missing.
template <class More>
void ycb_delivered(const std::string& rel, const char* tag, const char* start, More more) {
  if (!magpie::test::data_exists(rel)) {
    WARN("SKIPPED: test data not found at " << magpie::test::data_path(rel));
    return;
  }
  Booted b(1, fresh_storage(tag));
  std::string why;
  REQUIRE(b.boot(why));
  const std::string out = ycb_mission(b, rel, tag, start);
  INFO(out);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  more(b, out);
}

}  // namespace

TEST_CASE("mission: the mustard bottle is picked with a grasp whose way in keeps the hand off it", "[mission]") {
  // The arm moves joint-linearly: from home to the best grasp's pre-grasp the open hand swept
  // through the bottle's neck (the emulator's true mesh: hand/object collision). The motions
  // now check the way there against the model and take the next grasp whose way is clear.
  ycb_delivered("ycb/006_mustard_bottle/textured.obj", "mission-mustard", "mission start 1.05 0 0.546",
                [](Booted& b, const std::string&) {
                  CHECK(std::string(b.board.world().first_collision()) == "none");
                  // Weighed in the hand: within 10 % of the bottle's TRUE (published) mass.
                  const double weighed = weighed_mass(b), truth = b.board.world().object_mass();
                  INFO("weighed " << weighed << " kg, true " << truth << " kg");
                  CHECK(std::abs(weighed - truth) < 0.10 * truth);
                });
}

TEST_CASE("mission: the banana and the apple are closed across at an angle to the voxel grid and reach the person",
          "[mission][clearance]") {
  // Every closing axis across the banana runs at about 60 degrees to the planner's voxel grid,
  // and round the apple most do: with fingers opened 0.6 voxel beyond the contacts whatever the
  // axis, the contact voxels' own cubes reached into the fingers and every candidate collided
  // ("planning: no grasp"). The fingers now open beyond a cube's reach along the axis.
  struct Object {
    const char* rel;
    const char* tag;
    const char* start;
  };
  for (const Object& o : {Object{"ycb/011_banana/textured.obj", "mission-banana", "mission start 1.05 0 0.469"},
                          Object{"ycb/013_apple/textured.obj", "mission-apple", "mission start 1.05 0 0.486"}}) {
    INFO(o.rel);
    ycb_delivered(o.rel, o.tag, o.start, [&](Booted& b, const std::string& out) {
      CHECK(out.find("# mission plan voxels=") != std::string::npos);  // planned (no "no grasp")
      // With the normal pass on, the banana's best grasp closes at 16 degrees down: its lower finger,
      // fully open for the approach, met the desk (error 11). The jaws open to what the planner
      // checked (the grasp's width, the fingers' clearance and the approach margin, at most the
      // gripper's 85 mm) and the emulator's true world sees no collision on the way.
      CHECK(std::string(b.board.world().first_collision()) == "none");
      const std::size_t at = out.find(" opening=");
      REQUIRE(at != std::string::npos);
      const double opening_mm = std::atof(out.c_str() + at + 9);
      INFO("approach opening " << opening_mm << " mm");
      if (std::string(o.tag) == "mission-banana") CHECK(opening_mm < 1000 * b.board.desc().gripper.max_opening - 10);
    });
  }
}

TEST_CASE("mission: the potted meat can is carried by its body and not by its lid's rim", "[mission][contact]") {
  // The can's lid rim is 2-3 mm proud of its body over the top 8 mm. The best grasp from above
  // had its pads' top on the rim and the body 2-3 mm back below it: within the voxel contact band
  // it was a full pad (F1 0), on the true mesh the pads pressed the rim only (45 and 27 mm2) and the
  // can twisted out at the handover. F1 counts the pressed area within half a voxel now.
  ycb_delivered("ycb/010_potted_meat_can/textured.obj", "mission-meat", "mission start 1.05 0 0.492",
                [](Booted& b, const std::string&) {
                  // Judged on the true mesh: both pads press more than a rim's strip.
                  const auto& v = b.board.world().last_verdict();
                  CHECK(v.pads[0].area > 200e-6);
                  CHECK(v.pads[1].area > 200e-6);
                });
}

TEST_CASE("mission: the power drill, too heavy for its one grasp, is lost as it leaves the desk and the mission says so",
          "[mission]") {
  // The drill's model weighs about half the true 0.895 kg; its one planned grasp cannot hold the
  // true weight even squeezed at the gripper's 40 N, so the weighing lift loses it at once.
  // Judged by the emulator's true world: the drill stays on the desk, never with the person.
  // The model has no grasp that holds it: the handle's sides by the centre of mass, where a grasp
  // of the true mesh holds it, were not modelled (see README, the mission's weighing).
  const std::string rel = "ycb/035_power_drill/textured.obj";
  MAGPIE_REQUIRE_DATA(rel);
  Booted b(1, fresh_storage("mission-drill"));
  std::string why;
  REQUIRE(b.boot(why));
  const std::string file = magpie::test::temp_dir("mission-drill") + "/scene.json";
  std::ofstream(file) << "{\"name\":\"drill\",\"object\":{\"mesh\":\"" << magpie::test::data_path(rel)
                      << "\",\"x\":-0.15,\"y\":0}}\n";
  const std::string loaded = b.send("scene load " + file);
  INFO(loaded);
  REQUIRE(final_line(loaded).rfind("ok scene loaded", 0) == 0);
  b.send("mission start 1.05 0 0.479");
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(final_line(out).rfind("error:11 mission failed: weigh: object dropped as it left the desk", 0) == 0);
  CHECK(out.find("# mission weigh lost the object as it left the desk") != std::string::npos);
  CHECK(b.board.world().object_state() != magpie::emu::ObjectState::with_person);
  CHECK(b.board.world().last_verdict().reason == magpie::emu::GraspReason::slips_rotation);
  // Its mass unknown, it was lifted at the force the planner rates grasps at, the gripper's
  // full 40 N (judged as it left the desk: 2 mu F of friction).
  const double full = b.board.desc().gripper.max_force;
  CHECK(b.board.world().last_verdict().friction_capacity == Approx(2 * magpie::emu::kDefaultMu * full));
}

TEST_CASE("mission: black camera frames end it with an error naming the camera", "[mission]") {
  Booted b(1, fresh_storage("mission-black"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("fault inject camera_black");
  b.send(kStart);
  const std::string out = final_line(b.send("mission wait 600", kMissionTicks));
  INFO(out);
  CHECK(out.rfind("error:13 mission failed", 0) == 0);
  CHECK(out.find("camera") != std::string::npos);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::resting);
}

TEST_CASE("mission: dropped camera frames are taken again and the object still reaches the person", "[mission]") {
  Booted b(1, fresh_storage("mission-drops"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("fault inject camera_drop 5");  // every fifth frame the camera delivers is lost
  b.send(kStart);
  const std::string out = b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  // The far leg's line counts the failures of the whole capture: about one in five attempts.
  const std::size_t at = out.find("# mission capture leg=1 frames=");
  REQUIRE(at != std::string::npos);
  const std::size_t f = out.find("camera_failures=", at);
  REQUIRE(f != std::string::npos);
  const int failures = std::atoi(out.c_str() + f + std::strlen("camera_failures="));
  const int frames = std::atoi(out.c_str() + at + std::strlen("# mission capture leg=1 frames="));
  CHECK(frames >= 100);
  CHECK(failures >= frames / 5 - 1);
  CHECK(failures <= frames / 4 + 1);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
}

TEST_CASE("mission: a camera that delivers no frame at all ends it with an error naming the camera", "[mission]") {
  Booted b(1, fresh_storage("mission-nocamera"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("fault inject camera_drop 1");  // every frame lost
  b.send(kStart);
  const std::string out = final_line(b.send("mission wait 600", kMissionTicks));
  INFO(out);
  CHECK(out.rfind("error:11 mission failed", 0) == 0);
  CHECK(out.find("camera") != std::string::npos);
  CHECK(out.find("no frame in 0.5 s at viewpoint 1") != std::string::npos);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::resting);
}

TEST_CASE("mission: an untextured box ends it with the texture error after modeling, and it stays untouched", "[mission]") {
  Booted b(1, fresh_storage("mission-plain"));
  std::string why;
  REQUIRE(b.boot(why));
  load_scene_with(b, "builtin:plain", "600", "mission-plain");
  b.send(kStart);
  const std::string out = final_line(b.send("mission wait 1800", kMissionTicks));
  INFO(out);
  CHECK(out.rfind("error:13 mission failed", 0) == 0);
  // The measured cause, whichever of the two texture tests refused it: the share of its surface
  // with texture, or (a handful left standing there) the points on it.
  CHECK(out.find("modeling") != std::string::npos);
  CHECK((out.find("textured (need") != std::string::npos || out.find("model points on the object") != std::string::npos));
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::resting);
}

TEST_CASE("mission: an object out of the arm's reach ends it with an error", "[mission]") {
  Booted b(1, fresh_storage("mission-unreachable"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("mission start 1.05 0 1.6");  // floating 1.6 m up: no viewpoint is reachable
  const std::string out = final_line(b.send("mission wait 600", kMissionTicks));
  INFO(out);
  CHECK(out.rfind("error:15 mission failed", 0) == 0);
  CHECK(out.find("viewpoints reachable") != std::string::npos);
}

TEST_CASE("mission: a slipping grasp is detected as a drop", "[mission]") {
  Booted b(1, fresh_storage("mission-slip"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send("fault inject grasp_slip 1.5");
  b.send(kStart);
  const std::string out = final_line(b.send("mission wait 1800", kMissionTicks));
  INFO(out);
  CHECK(out.rfind("error:11 mission failed", 0) == 0);
  CHECK((out.find("dropped") != std::string::npos || out.find("slipped") != std::string::npos));
  CHECK(b.board.world().object_state() != magpie::emu::ObjectState::with_person);
}

TEST_CASE("mission: estop pauses it and ~ resumes, abort ends it", "[mission]") {
  Booted b(1, fresh_storage("mission-estop"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send(kStart);
  for (int i = 0; i < 400; ++i) b.fw.tick();  // on the way to the standoff
  b.port.push("!");
  for (int i = 0; i < 200; ++i) b.fw.tick();
  const std::string paused = b.send("mission status");
  CHECK(paused.find("(paused)") != std::string::npos);
  b.port.push("~");
  for (int i = 0; i < 20; ++i) b.fw.tick();
  const std::string resumed = b.send("mission status");
  CHECK(resumed.find("(paused)") == std::string::npos);
  CHECK(resumed.find("# mission resumed") != std::string::npos);
  CHECK(final_line(b.send("mission abort")) == "ok mission aborted");
  CHECK(final_line(b.send("mission status")).find("state=aborted") != std::string::npos);
}

TEST_CASE("mission prior: a density that is zero, negative, not a number or absurd is refused and the prior stays",
          "[mission]") {
  Booted b(1, fresh_storage("mission-prior"));
  std::string why;
  REQUIRE(b.boot(why));
  CHECK(final_line(b.send("mission prior")) == "ok mission prior density=500kg/m3");
  auto refused = [&](const char* line, const char* code) {
    const std::string r = final_line(b.send(line));
    INFO(line << " -> " << r);
    CHECK(r.rfind(code, 0) == 0);
    CHECK(final_line(b.send("mission prior")) == "ok mission prior density=500kg/m3");
  };
  // Out of the range a household object's density takes: error 4 (out_of_range).
  for (const char* line : {"mission prior 0", "mission prior -0", "mission prior -600", "mission prior 49.9",
                           "mission prior 5001", "mission prior 1e9"})
    refused(line, "error:4 ");
  // Not a finite number at all: error 3 (bad_argument).
  for (const char* line : {"mission prior nan", "mission prior NaN", "mission prior -nan", "mission prior inf",
                           "mission prior 1e400", "mission prior 900kg", "mission prior x"})
    refused(line, "error:3 ");
  CHECK(final_line(b.send("mission prior 900")) == "ok mission prior density=900kg/m3");
  CHECK(final_line(b.send("mission prior nan")).rfind("error:3 ", 0) == 0);
  CHECK(final_line(b.send("mission prior")) == "ok mission prior density=900kg/m3");
  // Not changed under a running mission's plans (its progress lines come between the replies).
  auto reply = [&](const char* line) {  // the last line that is a reply (ok ... or error:...)
    const std::string out = b.send(line);
    std::string last;
    for (std::size_t at = 0; at < out.size();) {
      const std::size_t eol = std::min(out.find('\n', at), out.size());
      const std::string l = out.substr(at, eol - at);
      if (l.rfind("ok ", 0) == 0 || l.rfind("error:", 0) == 0) last = l;
      at = eol + 1;
    }
    return last;
  };
  REQUIRE(reply(kStart).rfind("ok mission started", 0) == 0);
  CHECK(reply("mission prior 600").rfind("error:5 ", 0) == 0);
  CHECK(reply("mission prior") == "ok mission prior density=900kg/m3");
  CHECK(reply("mission abort") == "ok mission aborted");
}

namespace {

// The scene loaded now with its object's TRUE mass set to `kg`: the mission's model weighs its
// volume times the density prior (500 kg/m3) whatever the object really weighs (the default
// box about 0.51 kg).
void load_with_true_mass(Booted& b, double kg, const char* dir) {
  std::string scene = b.send("scene show");
  REQUIRE(scene.find("{\n") != std::string::npos);
  scene = scene.substr(scene.find("{\n"));
  scene = scene.substr(0, scene.rfind("\nok ") + 1);
  const std::string mass = "\"mass\": ";  // the object's (nothing else in a scene has a mass)
  const std::size_t at = scene.find(mass);
  REQUIRE(at != std::string::npos);
  const std::size_t end = scene.find(',', at);
  REQUIRE(end != std::string::npos);
  scene.replace(at, end - at, mass + std::to_string(kg));
  const std::string file = magpie::test::temp_dir(dir) + "/scene.json";
  std::ofstream(file) << scene;
  const std::string loaded = b.send("scene load " + file);
  INFO(loaded);
  REQUIRE(final_line(loaded).rfind("ok scene loaded", 0) == 0);
  REQUIRE(b.board.world().object_mass() == Approx(kg));
}

// A mission watched tick by tick in the TRUE world: whether the object ever fell (it left the
// hand anywhere but on its support), and where it stood once a set-down let go of it.
struct Watched {
  std::string out;
  bool fell = false;
  bool set_down = false;
  magpie::Pose3 after_set_down = magpie::Pose3::Identity();
  std::vector<double> lift_force;  // the emulated gripper's commanded squeeze as each lift began [N]
};

// estop_in_set_down: an emergency stop 0.3 s into the set-down (the arm stops with the object in
// the hand), resumed 2 s later.
Watched watch_mission(Booted& b, const char* start, bool estop_in_set_down = false) {
  using magpie::fw::MissionState;
  Watched w;
  w.out = b.send(start);
  bool in_set_down = false;
  std::uint64_t set_down_us = 0;
  int presses = 0;
  MissionState last = MissionState::idle;
  for (int i = 0; i < kMissionTicks && !b.fw.mission().finished(); ++i) {
    b.fw.tick();
    w.fell = w.fell || b.board.world().object_state() == magpie::emu::ObjectState::falling;
    const MissionState s = b.fw.mission().state();
    if (s == MissionState::lift && last != MissionState::lift) w.lift_force.push_back(b.board.emu_gripper().commanded_force());
    last = s;
    if (s == MissionState::set_down) {
      const std::uint64_t t = b.board.clock().now_us();
      if (!in_set_down) set_down_us = t;
      in_set_down = true;
      if (estop_in_set_down && presses == 0 && t - set_down_us >= 300000) b.port.push("!"), ++presses;
      if (estop_in_set_down && presses == 1 && t - set_down_us >= 2300000) b.port.push("~"), ++presses;
    } else if (in_set_down && !w.set_down) {  // the hand has left it (stow, or the mission ended)
      w.set_down = true;
      w.after_set_down = b.board.world().object_pose();
    }
  }
  w.out += b.port.take_output();
  return w;
}

// Where a set-down left the box against where it stood before it was picked: the centre's
// horizontal and vertical shift [m], the turn [rad] and the tilt of its vertical axis [rad].
struct PoseError {
  double xy = 0, z = 0, turn = 0, tilt = 0;
};

PoseError pose_error(const magpie::Pose3& before, const magpie::Pose3& after) {
  PoseError e;
  e.xy = (after.translation() - before.translation()).head<2>().norm();
  e.z = std::abs(after.translation().z() - before.translation().z());
  e.turn = Eigen::AngleAxisd(before.linear().transpose() * after.linear()).angle();
  const Eigen::Vector3d up = before.linear().transpose() * Eigen::Vector3d::UnitZ();  // the box's axis that stood up
  e.tilt = std::acos(std::clamp((after.linear() * up).z(), -1.0, 1.0));
  return e;
}

// The numbers after `key` in the console output's lines that start with `prefix`, in order.
std::vector<double> figures(const std::string& out, const std::string& prefix, const std::string& key) {
  std::vector<double> v;
  for (std::size_t at = out.find(prefix); at != std::string::npos; at = out.find(prefix, at + 1)) {
    const std::size_t eol = out.find('\n', at);
    const std::size_t k = out.find(key, at);
    if (k != std::string::npos && k < eol) v.push_back(std::atof(out.c_str() + k + key.size()));
  }
  return v;
}

}  // namespace

namespace {

// A set-down leaves the object where the model it was planned from has it: within a voxel of
// the planner's model (5 mm) across the desk, standing on it (its centre back at its height to
// 2 mm), turned and tilted by under 2 degrees (the seat's tolerance on a face); a re-grasp is
// planned on that same model.
constexpr double kSetDownXyM = 0.005, kSetDownZM = 0.002, kSetDownDeg = 2.0;

void check_set_down(const magpie::Pose3& before, const Watched& w) {
  REQUIRE(w.set_down);
  const PoseError e = pose_error(before, w.after_set_down);
  INFO("set down " << e.xy * 1000 << " mm across, " << e.z * 1000 << " mm up, turned " << magpie::rad2deg(e.turn)
                   << " deg, tilted " << magpie::rad2deg(e.tilt) << " deg");
  CHECK(e.xy < kSetDownXyM);
  CHECK(e.z < kSetDownZM);
  CHECK(magpie::rad2deg(e.turn) < kSetDownDeg);
  CHECK(magpie::rad2deg(e.tilt) < kSetDownDeg);
  WARN("set-down pose error: " << e.xy * 1000 << " mm across, " << e.z * 1000 << " mm up, "
                               << magpie::rad2deg(e.turn) << " deg turned, " << magpie::rad2deg(e.tilt) << " deg tilted");
}

// `mission status` after a re-plan: its line, and the phases of the re-plan and the set-down.
std::string status_after_replan(Booted& b) {
  const std::string status = b.send("mission status");
  INFO(status);
  CHECK(status.find("\nreplan weighed ") != std::string::npos);
  CHECK(status.find("phase replan ") != std::string::npos);
  CHECK(status.find("phase set_down ") != std::string::npos);
  return status;
}

}  // namespace

TEST_CASE("mission: weighed over its grasp's rating, the can is set down, re-grasped with a grasp rated for it and handed over",
          "[mission][regrasp]") {
  // The built-in can made 1.6 kg (the model, at the 500 kg/m3 prior, weighs 0.2 kg): the grasp
  // planned first (rated 1.36 kg) lifts it at 40 N, the weighing finds it over 1.1 times that
  // rating, the re-plan for the weighed mass finds grasps from above rated for it, and the can
  // goes back down where it stood before the hand takes the new grasp. Judged by the emulator's
  // TRUE world: never fallen, set down in place, with the person at the end.
  constexpr double kTrueKg = 1.6;
  constexpr const char* kCanStart = "mission start 1.05 0 0.50";
  Booted b(1, fresh_storage("mission-regrasp"));
  std::string why;
  REQUIRE(b.boot(why));
  load_scene_with(b, "builtin:can", "600", "mission-regrasp");
  load_with_true_mass(b, kTrueKg, "mission-regrasp");
  const magpie::Pose3 before = b.board.world().object_pose();
  const Watched w = watch_mission(b, kCanStart);
  INFO(w.out);
  CHECK(b.fw.mission().state() == magpie::fw::MissionState::done);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  CHECK_FALSE(w.fell);
  CHECK(std::string(b.board.world().first_collision()) == "none");
  check_set_down(before, w);
  // Weighed twice, each within 10 % of the TRUE mass; the first over 1.1 times the rating of
  // the grasp it was lifted by, the second under the new grasp's.
  const auto kg = figures(w.out, "# mission weigh mass=", "mass=");
  const auto rated = figures(w.out, "# mission weigh mass=", "grasp planned to hold ");
  REQUIRE(kg.size() == 2);
  REQUIRE(rated.size() == 2);
  for (double m : kg) CHECK(std::abs(m - kTrueKg) < 0.10 * kTrueKg);
  CHECK(kg[0] > 1.1 * rated[0]);
  CHECK(kg[1] <= rated[1]);
  CHECK(w.out.find("# mission replan weighed") != std::string::npos);
  CHECK(w.out.find(": set down for the best of") != std::string::npos);
  CHECK(w.out.find("# mission set_down") != std::string::npos);
  // The squeeze: the gripper's 40 N while over the rating, then 30 N times the second weighing
  // over the mass the new grasp was planned for (the first weighing), at most 40 N.
  REQUIRE(w.lift_force.size() == 1);  // one lift: the first weighing went to the re-plan
  const double want = std::min(40.0, 30.0 * kg[1] / kg[0]);
  CHECK(w.lift_force[0] == Approx(want).margin(0.05 + 30.0 * 0.0005 / kg[0]));  // the printed masses' rounding
  CHECK(w.lift_force[0] <= 40.0);
  const auto verify_force = figures(w.out, "# mission verify held", "force=");
  REQUIRE(verify_force.size() == 1);
  CHECK(verify_force[0] == Approx(w.lift_force[0]).margin(1.0));
  // The console status reports the re-plan and the phases it took.
  const std::string status = status_after_replan(b);
  INFO(status);
  CHECK(status.find("weigh count=2 ") != std::string::npos);
  // The library entry: the model planned from, the grasps re-planned for the weighed mass (every
  // one rated for it), that mass, and the grasp the can was carried by among them.
  magpie::fw::ObjectLibrary lib;
  REQUIRE(lib.load(b.board.storage()).ok());
  REQUIRE(lib.count() == 1);
  const magpie::fw::LibraryEntry& e = lib.at(0);
  CHECK(e.weighed);
  CHECK(e.mass == Approx(kg[0]).margin(0.0005));
  CHECK(static_cast<std::size_t>(e.points) == b.fw.mission().work().points());
  auto stored = lib.load_grasps(b.board.storage(), e);
  REQUIRE(stored.ok());
  REQUIRE(!stored->empty());
  for (const auto& g : *stored) CHECK(g.hold_mass >= e.mass);
  const magpie::grasp::Grasp& held = b.fw.mission().work().motion().grasp;
  bool among = false;
  for (const auto& g : *stored) among = among || (g.center - held.center).norm() < 1e-6;
  CHECK(among);
  CHECK(final_line(b.send("library show obj1")) == "ok library entry obj1");

  // The same can at the same place again: the library's grasps, rated for what it weighs, carry
  // it without a re-plan.
  load_with_true_mass(b, kTrueKg, "mission-regrasp-again");  // the scene shown is the can's now
  const Watched again = watch_mission(b, kCanStart);
  INFO(again.out);
  CHECK(again.out.find("# mission library hit obj1") != std::string::npos);
  CHECK(again.out.find("# mission replan") == std::string::npos);
  CHECK(again.out.find("# mission weigh within what the grasp holds") != std::string::npos);
  CHECK(b.fw.mission().state() == magpie::fw::MissionState::done);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
  CHECK_FALSE(again.fell);
}

TEST_CASE("mission: weighed over every grasp's rating, the box is set down where it stood and the mission ends with the reason",
          "[mission][regrasp]") {
  // The default box made 0.9 kg: its grasp (rated 0.59 kg) lifts it at 40 N, but no grasp of its
  // model is rated for 0.9 kg (the best 0.62). Not carried on a grasp rated below what it weighs
  // (at 30 N the same grasp let a 0.9 kg box slip out as the carry turned it): set back down,
  // the arm folded, error 15 naming the weighed mass. The TRUE world: never fallen, standing
  // where it stood.
  constexpr double kTrueKg = 0.9;
  Booted b(1, fresh_storage("mission-no-regrasp"));
  std::string why;
  REQUIRE(b.boot(why));
  load_with_true_mass(b, kTrueKg, "mission-no-regrasp");
  const magpie::Pose3 before = b.board.world().object_pose();
  // An emergency stop during the set-down, with the box in the hand 3.3 cm up, and a resume: the
  // set-down goes on from where the arm stopped.
  const Watched w = watch_mission(b, kStart, true);
  INFO(w.out);
  CHECK(w.out.find("# mission paused in=set_down") != std::string::npos);
  CHECK(w.out.find("# mission resumed in=set_down") != std::string::npos);
  CHECK(b.fw.mission().state() == magpie::fw::MissionState::failed);
  CHECK(b.fw.mission().last_error().code == magpie::Err::infeasible);
  CHECK(std::string(b.fw.mission().last_error().text).find("weigh: no grasp holds the weighed 0.") != std::string::npos);
  CHECK(w.out.find("# mission failed in=set_down error:15 weigh: no grasp holds the weighed") != std::string::npos);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::resting);
  CHECK_FALSE(w.fell);
  CHECK(std::string(b.board.world().first_collision()) == "none");
  check_set_down(before, w);
  // Weighed within 10 % of the TRUE mass, held at the gripper's 40 N from then on, and the reason
  // in the status; the hand open and the arm folded.
  const double weighed = weighed_mass(b);
  CHECK(std::abs(weighed - kTrueKg) < 0.10 * kTrueKg);
  CHECK(w.lift_force.empty());  // never lifted further than the weighing's 3.3 cm
  const std::string status = status_after_replan(b);
  INFO(status);
  CHECK(status.find(": set down") != std::string::npos);
  CHECK(status.find("force=40.0N") != std::string::npos);
  const auto g = b.board.gripper().state();
  CHECK_FALSE(g.contact[0]);
  CHECK_FALSE(g.contact[1]);
  const auto a = b.board.arm().state();
  for (int j = 0; j < magpie::kArmJoints; ++j) CHECK(std::abs(a.q[j] - b.board.desc().arm_home[j]) < 0.02);
  CHECK(b.fw.mission().library().count() == 0);  // nothing stored for grasps that cannot hold it
}

TEST_CASE("mission: an emergency stop during the capture and a resume, and the box still reaches the person", "[mission]") {
  // The resume shifted every time mark by the pause, the capture's viewpoint index with it
  // (2000005 of 80 after a 2 s stop): `magpie run` crashed on a stop in the far leg.
  Booted b(1, fresh_storage("mission-estop-capture"));
  std::string why;
  REQUIRE(b.boot(why));
  b.send(kStart);
  auto run_for = [&](double seconds) {
    const std::uint64_t until = b.board.clock().now_us() + static_cast<std::uint64_t>(seconds * 1e6);
    while (b.board.clock().now_us() < until) b.fw.tick();
  };
  for (int i = 0; i < kMissionTicks && b.fw.mission().state() != magpie::fw::MissionState::capture; ++i) b.fw.tick();
  REQUIRE(b.fw.mission().state() == magpie::fw::MissionState::capture);
  run_for(5.0);  // a few viewpoints in
  b.port.push("!");
  run_for(2.0);
  b.port.push("~");
  const std::string out = b.port.take_output() + b.send("mission wait 1800", kMissionTicks);
  INFO(out);
  CHECK(out.find("# mission paused in=capture") != std::string::npos);
  CHECK(out.find("# mission resumed in=capture") != std::string::npos);
  // Every viewpoint of the leg taken (with the index shifted, the rest of the leg was skipped when
  // the stop came while a frame was being taken, and the arm sent to garbage when it came while
  // the arm moved).
  const auto views = figures(out, "# mission capture_plan leg=0 ", "views=");
  const auto frames = figures(out, "# mission capture leg=0 ", "frames=");
  REQUIRE(views.size() == 1);
  REQUIRE(frames.size() == 1);
  CHECK(frames[0] == views[0]);
  CHECK(final_line(out).rfind("ok mission state=done", 0) == 0);
  CHECK(b.board.world().object_state() == magpie::emu::ObjectState::with_person);
}
