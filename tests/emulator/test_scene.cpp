// Scene files: the built-in default, round trips, relative mesh paths, every bad input named;
// and the emulator's console commands that load and show scenes, inject faults, report truth.
#include <catch2/catch.hpp>
#include <cstring>
#include <fstream>
#include <string>

#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/emulator_commands.hpp"
#include "boards/emulator/scene.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;
using namespace magpie::emu;

namespace {

void write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

std::string scene_error(const std::string& text) {
  auto doc = json::parse(text);
  if (!doc) return doc.error().text;
  auto s = parse_scene(*doc, ".");
  REQUIRE_FALSE(s.ok());
  return s.error().text;
}

// Runs one emulator console command in-process; returns the final line ("ok ..." / "error:N ...").
std::string run(EmulatorConsole& console, std::initializer_list<const char*> words, std::string* data = nullptr) {
  fw::Args a;
  auto it = words.begin();
  a.verb = *it++;
  for (; it != words.end(); ++it) a.v[a.n++] = *it;
  const fw::CommandGroup g = console.commands();
  for (const fw::Command& c : g.commands) {
    if (a.verb != c.verb) continue;
    fw::Reply out;
    fw::Pending later;
    const Status s = c.fn(g.ctx, a, out, later);
    if (data) *data = out.data();
    if (!s) return "error:" + std::to_string(static_cast<int>(s.code())) + " " + s.message();
    return std::string("ok ") + out.summary_text();
  }
  return "unknown";
}

EmulatorOptions options() {
  EmulatorOptions o;
  o.storage_root = test::temp_dir("scene");
  return o;
}

}  // namespace

TEST_CASE("default scene: desk ahead of the start, object on it, person elsewhere, closed room", "[scene]") {
  const Scene s = default_scene();
  CHECK(s.object.mesh.rfind("builtin:", 0) == 0);
  CHECK(s.desk.box.center.x() - 0.5 * s.desk.box.size.x() > s.robot_start.x);  // in front
  CHECK(std::abs(s.object.x) <= 0.5 * s.desk.box.size.x());
  CHECK((s.person.position - s.desk.box.center).norm() > 1.5);
  CHECK(s.walls.size() == 4);
}

TEST_CASE("scene JSON round-trips through the writer and the reader", "[scene]") {
  Scene s = default_scene();
  s.name = "round";
  s.object.yaw = 0.25;
  s.faults.camera_drop_every = 5;
  s.faults.grasp_slip_after_s = 1.5;
  auto doc = json::parse(scene_to_json(s));
  REQUIRE(doc.ok());
  auto back = parse_scene(*doc, ".");
  REQUIRE(back.ok());
  CHECK(back->name == "round");
  CHECK(back->object.yaw == 0.25);
  CHECK(back->walls.size() == s.walls.size());
  CHECK(back->obstacles[0].yaw == s.obstacles[0].yaw);
  CHECK(back->faults.camera_drop_every == 5);
  CHECK(back->faults.grasp_slip_after_s == 1.5);
  CHECK(back->light_dir.isApprox(s.light_dir));
  // Writing what was read gives the same text again (the light is re-normalised once).
  auto again = parse_scene(*json::parse(scene_to_json(*back)), ".");
  REQUIRE(again.ok());
  CHECK(scene_to_json(*again) == scene_to_json(*back));
}

TEST_CASE("scene files resolve mesh paths against their folder", "[scene]") {
  const std::string dir = test::temp_dir("scene_files");
  write_file(dir + "/s.json", R"({"name": "mine", "object": {"mesh": "meshes/thing.obj", "x": 0.1}})");
  auto s = load_scene(dir + "/s.json");
  REQUIRE(s.ok());
  CHECK(resolve_mesh_path(*s) == dir + "/meshes/thing.obj");
  CHECK(s->object.x == 0.1);
}

TEST_CASE("bad scene files give clear errors", "[scene]") {
  CHECK(scene_error(R"({"desk": {"height": -1}})").find("desk height must be > 0") != std::string::npos);
  CHECK(scene_error(R"({"objekt": {}})").find("unknown member \"objekt\" in scene") != std::string::npos);
  CHECK(scene_error(R"({"object": {"x": 0}})").find("\"mesh\" missing") != std::string::npos);
  CHECK(scene_error(R"({"object": {"mesh": "builtin:box", "x": 5}})").find("off the") != std::string::npos);
  CHECK(scene_error(R"({"room": {"walls": [{"from": [0, 0], "to": [0, 0]}]}})").find("zero length") != std::string::npos);
  CHECK(scene_error(R"({"room": {"obstacles": [{"center": [1, 1], "size": [1]}]}})").find("array of 2 numbers") !=
        std::string::npos);
  CHECK(scene_error(R"({"seed": 1.5})").find("whole number") != std::string::npos);
  CHECK(scene_error(R"({"light": [0, 0, 0]})").find("light direction") != std::string::npos);
  CHECK(scene_error(R"({"faults": {"joint_freeze": 9}})").find("joint_freeze") != std::string::npos);
  CHECK(scene_error(R"({"robot": {"x": 1.2, "y": 0}})").find("inside the desk") != std::string::npos);
  const std::string dir = test::temp_dir("scene_bad");
  write_file(dir + "/broken.json", "{\n  \"name\": \"x\",\n}\n");
  auto broken = load_scene(dir + "/broken.json");
  REQUIRE_FALSE(broken.ok());
  CHECK(std::string(broken.error().text) == "broken.json: line 3 col 1: trailing comma in object");
  auto missing = load_scene(dir + "/none.json");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code == Err::not_found);
  // A scene naming a mesh file that is not there fails at load with the path.
  write_file(dir + "/nomesh.json", R"({"object": {"mesh": "gone.obj"}})");
  auto nomesh = load_scene(dir + "/nomesh.json");
  REQUIRE(nomesh.ok());
  EmulatorBoard b(options());
  const Status st = b.load_scene(*nomesh);
  REQUIRE_FALSE(st.ok());
  CHECK(std::string(st.message()).find("gone.obj") != std::string::npos);
  CHECK(b.world().loaded());  // the previous world stays usable
}

TEST_CASE("console: scene load/show, world status, fault inject/list/clear", "[scene][console]") {
  EmulatorBoard b(options());
  EmulatorConsole console(b);
  std::string data;
  CHECK(run(console, {"scene", "show"}, &data) == "ok scene default");
  CHECK(data.find("\"builtin:box\"") != std::string::npos);
  CHECK(run(console, {"world", "status"}, &data).find("ok world scene=default object=resting held=0") == 0);
  CHECK(data.find("state=resting") != std::string::npos);

  const std::string dir = test::temp_dir("scene_console");
  write_file(dir + "/can.json", R"({"name": "can_scene", "object": {"mesh": "builtin:can", "y": 0.1},
                                   "faults": {"can_silent_node": 12}})");
  CHECK(run(console, {"scene", "load", (dir + "/can.json").c_str()}).find("ok scene loaded can_scene object=builtin:can") == 0);
  CHECK(run(console, {"fault", "list"}) == "ok faults can_silent:12");
  CHECK(run(console, {"fault", "inject", "camera_drop", "3"}).find("camera_drop:3") != std::string::npos);
  CHECK(run(console, {"fault", "inject", "joint_freeze", "2"}).find("joint_freeze:2") != std::string::npos);
  CHECK(run(console, {"fault", "inject", "grasp_slip", "4"}).find("grasp_slip:4.0s") != std::string::npos);
  CHECK(run(console, {"fault", "inject", "storage_cutoff", "100"}).find("storage_cutoff:100") != std::string::npos);
  CHECK(run(console, {"fault", "inject", "camera_black"}).find("camera_black") != std::string::npos);
  CHECK(run(console, {"fault", "inject", "arm_fault"}).find("arm_fault") != std::string::npos);
  char d[200];
  b.describe(d, sizeof d);
  CHECK(std::strstr(d, "camera_drop:3,camera_black,joint_freeze:2,arm_fault,grasp_slip:4.0s,storage_cutoff:100,can_silent:12"));
  CHECK(run(console, {"fault", "inject", "joint_freeze", "9"}).find("error:4") == 0);
  CHECK(run(console, {"fault", "inject", "warp_drive"}).find("error:3 usage") == 0);
  CHECK(run(console, {"fault", "clear"}) == "ok fault cleared");
  CHECK(run(console, {"fault", "list"}) == "ok faults none");
  CHECK(run(console, {"scene", "load", (dir + "/none.json").c_str()}).find("error:10") == 0);
  CHECK(run(console, {"scene", "load", "default"}).find("ok scene loaded default") == 0);
  CHECK(run(console, {"scene"}).find("error:3 usage") == 0);

  // magpie run --scene FILE loads it at init.
  cli::RunOptions opt;
  opt.scene = dir + "/can.json";
  REQUIRE(console.init(opt).ok());
  CHECK(b.world().scene().name == "can_scene");
  opt.scene = dir + "/none.json";
  CHECK_FALSE(console.init(opt).ok());
}
