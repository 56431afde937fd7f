// The emulator's scene description: the room's floor plan (walls, box obstacles), the desk,
// the object on it, a person, the robot's start pose, the light, the seed, and faults to
// inject at start. Read from a small JSON file or taken from the built-in default, which needs
// no external data. Units: metres, radians; world z up, floor at z = 0.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/json.hpp"
#include "algo/core/result.hpp"

namespace magpie::emu {

struct Wall {
  Vec2 a = Vec2::Zero(), b = Vec2::Zero();  // centre line end points
  double thickness = 0.1;
};

// A box standing on the floor, yawed about its centre.
struct FloorBox {
  Vec2 center = Vec2::Zero();
  Vec2 size = Vec2(0.5, 0.5);  // along its own x, y
  double yaw = 0;
  double height = 0.5;
};

struct Desk {
  FloorBox box{Vec2(1.2, 0.0), Vec2(0.6, 1.0), 0.0, 0.45};
  std::uint64_t texture_seed = 7;
};

struct SceneObject {
  std::string mesh = "builtin:box";  // an OBJ path (relative to the scene file) or builtin:NAME
  double x = 0, y = 0, yaw = 0;       // on the desk, in the desk's frame (from its centre)
  double mass = 0;                    // [kg]; 0: the YCB published mass if known, else volume x density
  double density = 600;               // [kg/m^3] when the mass is not given
  std::uint64_t texture_seed = 11;    // built-in objects' label pattern
};

struct Person {
  Vec2 position = Vec2(-1.2, 1.5);
  double hand_height = 1.0;  // where the person takes an object at handover [m]
  double pull = 5.0;         // force the person pulls with while taking it [N]
};

// Faults active from the start (the console can inject and clear the same ones).
struct SceneFaults {
  std::uint32_t camera_drop_every = 0;  // drop every n-th frame (0: none)
  bool camera_black = false;
  int joint_freeze = 0;                 // 1..6, 0: none
  bool arm_fault = false;
  double grasp_slip_after_s = 0;        // a held object slips after this long (0: never)
  long storage_cutoff_bytes = -1;       // writes stop after this many bytes (-1: never)
  int can_silent_node = 0;              // CAN node id that stops answering (0: none)
};

struct Scene {
  std::string name = "default";
  std::string base_dir;  // folder of the scene file, for relative mesh paths
  std::vector<Wall> walls;
  std::vector<FloorBox> obstacles;
  Desk desk;
  SceneObject object;
  Person person;
  Pose2 robot_start;
  Vec3 light_dir = Vec3(0.3, -0.4, 1.0).normalized();  // towards the light
  std::uint64_t seed = 1;
  SceneFaults faults;
};

// Desk in front of the robot's start, a textured built-in box on it, a person elsewhere, a
// closed room with one obstacle.
Scene default_scene();

Result<Scene> parse_scene(const json::Value& doc, const std::string& base_dir);
Result<Scene> load_scene(const std::string& path);
std::string scene_to_json(const Scene& s);
// The site map the firmware is given (firmware/site.hpp layout): walls, obstacles, desk, person.
std::string site_to_json(const Scene& s);

// Resolves SceneObject::mesh against the scene's folder (builtin names pass through).
std::string resolve_mesh_path(const Scene& s);

}  // namespace magpie::emu
