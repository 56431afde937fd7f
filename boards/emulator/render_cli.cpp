// `magpie render`: a dataset of views on a ring around one object on the desk, with the
// cameras in the Middlebury par.txt layout and the object's true pose in scene.json, so
// modeling can be scored against ground truth.
#include "boards/emulator/render_cli.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"
#include "boards/emulator/scene.hpp"
#include "boards/emulator/world.hpp"
#include "boards/emulator/world_render.hpp"

namespace magpie::emu {
namespace {

const char* kUsage =
    "usage: magpie render (--object OBJ|builtin:NAME | --scene FILE) --views N [--radius M]\n"
    "                     [--elevation DEG] [--background black|scene] [--seed S] --out DIR\n"
    "  builtin names: box, can, bottle, plain. Defaults: radius 0.45 m, elevation 30 deg,\n"
    "  background scene, seed 1.\n";

struct RenderArgs {
  std::string object, scene, out, background = "scene";
  int views = 0;
  double radius = 0.45, elevation_deg = 30;
  std::uint64_t seed = 1;
};

bool parse_double(const char* s, double& v) {
  char* end = nullptr;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(v);
}

Result<RenderArgs> parse(int argc, char** argv) {
  RenderArgs a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) return Error::make(Err::bad_argument, "'%s' needs a value", k.c_str());
    const char* v = argv[++i];
    double d = 0;
    if (k == "--object") a.object = v;
    else if (k == "--scene") a.scene = v;
    else if (k == "--out") a.out = v;
    else if (k == "--background") a.background = v;
    else if (k == "--views") {
      if (!parse_double(v, d) || d < 1 || d > 100000 || d != std::floor(d))
        return Error::make(Err::bad_argument, "--views wants a positive integer, not '%s'", v);
      a.views = static_cast<int>(d);
    } else if (k == "--radius") {
      if (!parse_double(v, d) || d <= 0.05) return Error::make(Err::bad_argument, "--radius wants metres > 0.05, not '%s'", v);
      a.radius = d;
    } else if (k == "--elevation") {
      if (!parse_double(v, d) || d < -89 || d > 89) return Error::make(Err::bad_argument, "--elevation wants -89..89 degrees, not '%s'", v);
      a.elevation_deg = d;
    } else if (k == "--seed") {
      char* end = nullptr;
      a.seed = std::strtoull(v, &end, 10);
      if (end == v || *end) return Error::make(Err::bad_argument, "--seed wants an unsigned integer, not '%s'", v);
    } else {
      return Error::make(Err::bad_argument, "unknown option '%s'", k.c_str());
    }
  }
  if (a.object.empty() == a.scene.empty()) return Error::make(Err::bad_argument, "give exactly one of --object or --scene");
  if (a.views == 0) return Error::make(Err::bad_argument, "--views N is required");
  if (a.out.empty()) return Error::make(Err::bad_argument, "--out DIR is required");
  if (a.background != "black" && a.background != "scene")
    return Error::make(Err::bad_argument, "--background is black or scene, not '%s'", a.background.c_str());
  return a;
}

Result<mesh::Mesh> load_object(const std::string& spec, std::uint64_t seed) {
  if (spec.rfind("builtin:", 0) == 0) return mesh::make_builtin(std::string_view(spec).substr(8), seed);
  return mesh::load_obj(spec);
}

Status write_cameras(const std::string& path, const CameraModel& cam, const std::vector<Pose3>& poses) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Error::make(Err::io, "cannot write '%s'", path.c_str());
  std::fprintf(f, "%zu\n", poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    // x_cam = R x_world + t with R = R_wc^T, t = -R c.
    const Mat3 R = poses[i].linear().transpose();
    const Vec3 t = -R * poses[i].translation();
    std::fprintf(f, "view_%03zu.png %.10g 0 %.10g 0 %.10g %.10g 0 0 1", i, cam.fx, cam.cx, cam.fy, cam.cy);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) std::fprintf(f, " %.12g", R(r, c));
    std::fprintf(f, " %.12g %.12g %.12g\n", t.x(), t.y(), t.z());
  }
  const bool ok = std::fclose(f) == 0;
  return ok ? ok_status() : Status(Error::make(Err::io, "write to '%s' failed", path.c_str()));
}

// JSON string body: the mesh path is the only free text written.
std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (static_cast<unsigned char>(c) < 0x20) o += ' ';
    else o += c;
  }
  return o;
}

// What scene.json records of the rendered object, whichever way it was placed.
struct PlacedObject {
  std::string name;
  Pose3 pose = Pose3::Identity();  // mesh -> world
  Vec3 centre = Vec3::Zero();      // centre of its placed bounds
  double table_z = 0;
};

Status write_scene_json(const std::string& path, const RenderArgs& a, const std::string& mesh_ref, const PlacedObject& s,
                        const CameraModel& cam) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Error::make(Err::io, "cannot write '%s'", path.c_str());
  const Mat4 T = s.pose.matrix();
  const Vec3 c = s.centre;
  std::fprintf(f, "{\n  \"object\": {\"mesh\": \"%s\", \"name\": \"%s\",\n    \"pose\": [", json_escape(mesh_ref).c_str(),
               json_escape(s.name).c_str());
  for (int i = 0; i < 16; ++i) std::fprintf(f, "%s%.12g", i ? ", " : "", T(i / 4, i % 4));
  std::fprintf(f, "],\n    \"centre\": [%.9g, %.9g, %.9g]},\n", c.x(), c.y(), c.z());
  std::fprintf(f, "  \"table_z\": %.9g,\n", s.table_z);
  std::fprintf(f, "  \"camera\": {\"width\": %d, \"height\": %d, \"fx\": %.10g, \"fy\": %.10g, \"cx\": %.10g, \"cy\": %.10g},\n",
               cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy);
  std::fprintf(f, "  \"views\": %d, \"radius\": %.9g, \"elevation_deg\": %.9g, \"background\": \"%s\", \"seed\": %llu\n}\n",
               a.views, a.radius, a.elevation_deg, a.background.c_str(), static_cast<unsigned long long>(a.seed));
  const bool ok = std::fclose(f) == 0;
  return ok ? ok_status() : Status(Error::make(Err::io, "write to '%s' failed", path.c_str()));
}

std::vector<Pose3> ring_poses(const RenderArgs& a, const Vec3& centre) {
  const double el = deg2rad(a.elevation_deg);
  std::vector<Pose3> poses;
  for (int k = 0; k < a.views; ++k) {
    const double az = 2 * kPi * k / a.views;
    const Vec3 eye = centre + a.radius * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    poses.push_back(look_at(eye, centre));
  }
  return poses;
}

// --scene: the emulator's own world (room, desk, obstacles, the object where the scene puts
// it), seen exactly as the wrist camera would see it.
Status run_scene(const RenderArgs& a) {
  if (a.background == "black")
    return Error::make(Err::bad_argument, "--background black renders the object alone: use --object with it");
  auto scene = load_scene(a.scene);
  if (!scene) return scene.error();
  auto world = std::make_unique<World>(kEmulatorBoard);
  MAGPIE_TRY(world->load(*scene));
  auto view = std::make_unique<WorldRender>(kEmulatorBoard.camera);
  MAGPIE_TRY(view->load(*world));
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return Error::make(Err::io, "cannot create '%s': %s", a.out.c_str(), ec.message().c_str());
  PlacedObject placed;
  placed.name = world->object_mesh().name;
  placed.pose = world->object_pose();
  placed.centre = mesh::bounds(world->object_mesh(), placed.pose).centre().cast<double>();
  placed.table_z = scene->desk.box.height;
  const CameraModel& cam = kEmulatorBoard.camera;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(cam.width) * cam.height * 3);
  const std::vector<Pose3> poses = ring_poses(a, placed.centre);
  for (int k = 0; k < a.views; ++k) {
    if (!view->render(*world, poses[static_cast<std::size_t>(k)], rgb.data(), a.seed * 1000003ull + static_cast<std::uint64_t>(k)))
      return Error::make(Err::internal, "render failed: %s", view->last_error());
    char name[32];
    std::snprintf(name, sizeof name, "/view_%03d.png", k);
    MAGPIE_TRY(img::write_png(a.out + name, rgb.data(), cam.width, cam.height, 3));
  }
  MAGPIE_TRY(write_cameras(a.out + "/cameras_par.txt", cam, poses));
  MAGPIE_TRY(write_scene_json(a.out + "/scene.json", a, resolve_mesh_path(*scene), placed, cam));
  std::printf("ok rendered %d views of scene '%s' to %s\n", a.views, scene->name.c_str(), a.out.c_str());
  return ok_status();
}

Status run(const RenderArgs& a) {
  if (!a.scene.empty()) return run_scene(a);
  auto object = load_object(a.object, a.seed);
  if (!object) return object.error();
  auto scene = make_studio_scene(std::move(*object), a.seed);
  if (!scene) return scene.error();
  const StudioScene& s = **scene;
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return Error::make(Err::io, "cannot create '%s': %s", a.out.c_str(), ec.message().c_str());

  const CameraModel& cam = kEmulatorBoard.camera;
  Renderer renderer(cam);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(cam.width) * cam.height * 3);
  RenderOptions opt;
  opt.background_black = a.background == "black";
  const std::vector<Pose3> poses = ring_poses(a, s.object_centre());
  for (int k = 0; k < a.views; ++k) {
    opt.noise_seed = a.seed * 1000003ull + static_cast<std::uint64_t>(k);
    MAGPIE_TRY(renderer.render(s.view(), poses[static_cast<std::size_t>(k)], rgb.data(), opt));
    char name[32];
    std::snprintf(name, sizeof name, "/view_%03d.png", k);
    MAGPIE_TRY(img::write_png(a.out + name, rgb.data(), cam.width, cam.height, 3));
  }
  MAGPIE_TRY(write_cameras(a.out + "/cameras_par.txt", cam, poses));
  std::string mesh_ref = a.object;
  if (a.object.rfind("builtin:", 0) != 0) mesh_ref = std::filesystem::absolute(a.object, ec).string();
  PlacedObject placed{s.meshes[0].name, s.object_pose, s.object_centre(), s.table_z};
  MAGPIE_TRY(write_scene_json(a.out + "/scene.json", a, mesh_ref, placed, cam));
  std::printf("ok rendered %d views of '%s' to %s\n", a.views, s.meshes[0].name.c_str(), a.out.c_str());
  return ok_status();
}

}  // namespace

int render_main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(kUsage, stdout);
      return 0;
    }
  auto args = parse(argc, argv);
  if (!args) {
    std::fprintf(stderr, "error:%d %s\n%s", static_cast<int>(args.error().code), args.error().text, kUsage);
    return 2;
  }
  const Status s = run(*args);
  if (!s) {
    std::fprintf(stderr, "error:%d %s\n", static_cast<int>(s.code()), s.message());
    return 1;
  }
  return 0;
}

}  // namespace magpie::emu
