#include "boards/emulator/scene.hpp"

#include <cmath>
#include <cstdio>

namespace magpie::emu {

Scene default_scene() {
  Scene s;
  s.name = "default";
  // A 6 x 5 m room around the start, walls 10 cm thick on the boundary.
  const double x0 = -2.5, x1 = 3.5, y0 = -2.5, y1 = 2.5;
  s.walls = {{Vec2(x0, y0), Vec2(x1, y0), 0.1},
             {Vec2(x1, y0), Vec2(x1, y1), 0.1},
             {Vec2(x1, y1), Vec2(x0, y1), 0.1},
             {Vec2(x0, y1), Vec2(x0, y0), 0.1}};
  s.obstacles = {FloorBox{Vec2(0.6, -1.6), Vec2(0.6, 0.4), 0.3, 0.7}};
  // The desk 0.9 m ahead of the start (near edge), the box on it towards the robot.
  s.desk.box = FloorBox{Vec2(1.2, 0.0), Vec2(0.6, 1.0), 0.0, 0.45};
  s.object.mesh = "builtin:box";
  s.object.x = -0.15;
  s.object.y = 0.0;
  // Side-on to the robot: its 60 mm faces look left and right, where the capture arc sees
  // them, so the faces the hand closes on are both modeled.
  s.object.yaw = kPi / 2;
  s.person.position = Vec2(-1.2, 1.5);
  s.robot_start = Pose2{0.0, 0.0, 0.0};
  return s;
}

namespace {

Status read_vec2(const json::Value& obj, const char* key, Vec2& out, bool required) {
  if (!obj.find(key)) {
    if (required) return Error::make(Err::bad_argument, "line %d col %d: \"%s\" missing (need [x, y])", obj.line, obj.column, key);
    return {};
  }
  double v[2];
  MAGPIE_TRY(json::get_numbers(obj, key, v, 2));
  out = Vec2(v[0], v[1]);
  return {};
}

Status positive(const json::Value& at, const char* what, double v) {
  if (!(v > 0)) return Error::make(Err::out_of_range, "line %d col %d: %s must be > 0 (got %g)", at.line, at.column, what, v);
  return {};
}

Status read_floor_box(const json::Value& v, FloorBox& b, const char* where) {
  MAGPIE_TRY(json::check_keys(v, {"center", "size", "yaw", "height"}, where));
  MAGPIE_TRY(read_vec2(v, "center", b.center, true));
  MAGPIE_TRY(read_vec2(v, "size", b.size, true));
  auto yaw = json::get_number_or(v, "yaw", 0.0);
  if (!yaw) return yaw.error();
  b.yaw = *yaw;
  auto h = json::get_number_or(v, "height", b.height);
  if (!h) return h.error();
  b.height = *h;
  MAGPIE_TRY(positive(v, "size x", b.size.x()));
  MAGPIE_TRY(positive(v, "size y", b.size.y()));
  MAGPIE_TRY(positive(v, "height", b.height));
  return {};
}

Result<std::uint64_t> read_seed(const json::Value& obj, const char* key, std::uint64_t fallback) {
  const json::Value* v = obj.find(key);
  if (!v) return fallback;
  if (!v->is_number() || v->number < 0 || v->number > 9007199254740992.0 || std::floor(v->number) != v->number)
    return Error::make(Err::bad_argument, "line %d col %d: \"%s\" must be a whole number >= 0", v->line, v->column, key);
  return static_cast<std::uint64_t>(v->number);
}

#define MAGPIE_GET(dst, expr)        \
  do {                               \
    auto r_ = (expr);                \
    if (!r_) return r_.error();      \
    dst = *r_;                       \
  } while (0)

Status read_faults(const json::Value& v, SceneFaults& f) {
  MAGPIE_TRY(json::check_keys(v, {"camera_drop_every", "camera_black", "joint_freeze", "arm_fault", "grasp_slip_after_s",
                                  "storage_cutoff_bytes", "can_silent_node"},
                              "faults"));
  double d;
  MAGPIE_GET(d, json::get_number_or(v, "camera_drop_every", 0));
  if (d < 0 || d > 1e6) return Error::make(Err::out_of_range, "faults.camera_drop_every %g outside [0, 1e6]", d);
  f.camera_drop_every = static_cast<std::uint32_t>(d);
  MAGPIE_GET(f.camera_black, json::get_bool_or(v, "camera_black", false));
  MAGPIE_GET(d, json::get_number_or(v, "joint_freeze", 0));
  if (d < 0 || d > 6 || std::floor(d) != d) return Error::make(Err::out_of_range, "faults.joint_freeze %g: need 1..6 (0 none)", d);
  f.joint_freeze = static_cast<int>(d);
  MAGPIE_GET(f.arm_fault, json::get_bool_or(v, "arm_fault", false));
  MAGPIE_GET(f.grasp_slip_after_s, json::get_number_or(v, "grasp_slip_after_s", 0));
  if (f.grasp_slip_after_s < 0) return Error::make(Err::out_of_range, "faults.grasp_slip_after_s must be >= 0");
  MAGPIE_GET(d, json::get_number_or(v, "storage_cutoff_bytes", -1));
  f.storage_cutoff_bytes = static_cast<long>(d);
  MAGPIE_GET(d, json::get_number_or(v, "can_silent_node", 0));
  if (d < 0 || d > 127 || std::floor(d) != d) return Error::make(Err::out_of_range, "faults.can_silent_node %g: need 1..127 (0 none)", d);
  f.can_silent_node = static_cast<int>(d);
  return {};
}

bool inside_floor_box(const FloorBox& b, const Vec2& p) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const Vec2 d = p - b.center;
  const double lx = c * d.x() + s * d.y(), ly = -s * d.x() + c * d.y();
  return std::abs(lx) <= 0.5 * b.size.x() && std::abs(ly) <= 0.5 * b.size.y();
}

}  // namespace

Result<Scene> parse_scene(const json::Value& doc, const std::string& base_dir) {
  MAGPIE_TRY(json::check_keys(doc, {"name", "room", "desk", "object", "person", "robot", "light", "seed", "faults"}, "scene"));
  Scene s = default_scene();
  s.base_dir = base_dir;
  MAGPIE_GET(s.name, json::get_string_or(doc, "name", "scene"));
  MAGPIE_GET(s.seed, read_seed(doc, "seed", 1));

  if (const json::Value* room = doc.find("room")) {
    MAGPIE_TRY(json::check_keys(*room, {"walls", "obstacles"}, "room"));
    if (const json::Value* walls = room->find("walls")) {
      if (!walls->is_array()) return Error::make(Err::bad_argument, "line %d col %d: room.walls must be an array", walls->line, walls->column);
      s.walls.clear();
      for (const json::Value& w : walls->items) {
        MAGPIE_TRY(json::check_keys(w, {"from", "to", "thickness"}, "wall"));
        Wall wall;
        MAGPIE_TRY(read_vec2(w, "from", wall.a, true));
        MAGPIE_TRY(read_vec2(w, "to", wall.b, true));
        MAGPIE_GET(wall.thickness, json::get_number_or(w, "thickness", 0.1));
        MAGPIE_TRY(positive(w, "wall thickness", wall.thickness));
        if ((wall.a - wall.b).norm() < 1e-6)
          return Error::make(Err::bad_argument, "line %d col %d: wall has zero length", w.line, w.column);
        s.walls.push_back(wall);
      }
    }
    if (const json::Value* obs = room->find("obstacles")) {
      if (!obs->is_array()) return Error::make(Err::bad_argument, "line %d col %d: room.obstacles must be an array", obs->line, obs->column);
      s.obstacles.clear();
      for (const json::Value& o : obs->items) {
        FloorBox b;
        MAGPIE_TRY(read_floor_box(o, b, "obstacle"));
        s.obstacles.push_back(b);
      }
    }
  }
  if (const json::Value* desk = doc.find("desk")) {
    MAGPIE_TRY(json::check_keys(*desk, {"center", "size", "yaw", "height", "texture_seed"}, "desk"));
    FloorBox b = s.desk.box;
    MAGPIE_TRY(read_vec2(*desk, "center", b.center, false));
    MAGPIE_TRY(read_vec2(*desk, "size", b.size, false));
    MAGPIE_GET(b.yaw, json::get_number_or(*desk, "yaw", b.yaw));
    MAGPIE_GET(b.height, json::get_number_or(*desk, "height", b.height));
    MAGPIE_TRY(positive(*desk, "desk size x", b.size.x()));
    MAGPIE_TRY(positive(*desk, "desk size y", b.size.y()));
    MAGPIE_TRY(positive(*desk, "desk height", b.height));
    s.desk.box = b;
    MAGPIE_GET(s.desk.texture_seed, read_seed(*desk, "texture_seed", s.desk.texture_seed));
  }
  if (const json::Value* obj = doc.find("object")) {
    MAGPIE_TRY(json::check_keys(*obj, {"mesh", "x", "y", "yaw", "mass", "density", "texture_seed"}, "object"));
    SceneObject& o = s.object;
    MAGPIE_GET(o.mesh, json::get_string(*obj, "mesh"));
    if (o.mesh.empty()) return Error::make(Err::bad_argument, "line %d col %d: object.mesh is empty", obj->line, obj->column);
    MAGPIE_GET(o.x, json::get_number_or(*obj, "x", 0));
    MAGPIE_GET(o.y, json::get_number_or(*obj, "y", 0));
    MAGPIE_GET(o.yaw, json::get_number_or(*obj, "yaw", 0));
    MAGPIE_GET(o.mass, json::get_number_or(*obj, "mass", 0));
    MAGPIE_GET(o.density, json::get_number_or(*obj, "density", 600));
    MAGPIE_GET(o.texture_seed, read_seed(*obj, "texture_seed", o.texture_seed));
    if (o.mass < 0) return Error::make(Err::out_of_range, "object.mass %g must be >= 0", o.mass);
    MAGPIE_TRY(positive(*obj, "object density", o.density));
    if (std::abs(o.x) > 0.5 * s.desk.box.size.x() || std::abs(o.y) > 0.5 * s.desk.box.size.y())
      return Error::make(Err::out_of_range, "object at (%.3f, %.3f) from the desk centre is off the %.2f x %.2f m desk", o.x, o.y,
                         s.desk.box.size.x(), s.desk.box.size.y());
  }
  if (const json::Value* p = doc.find("person")) {
    MAGPIE_TRY(json::check_keys(*p, {"position", "hand_height", "pull"}, "person"));
    MAGPIE_TRY(read_vec2(*p, "position", s.person.position, true));
    MAGPIE_GET(s.person.hand_height, json::get_number_or(*p, "hand_height", s.person.hand_height));
    MAGPIE_GET(s.person.pull, json::get_number_or(*p, "pull", s.person.pull));
    MAGPIE_TRY(positive(*p, "person hand_height", s.person.hand_height));
  }
  if (const json::Value* r = doc.find("robot")) {
    MAGPIE_TRY(json::check_keys(*r, {"x", "y", "yaw"}, "robot"));
    MAGPIE_GET(s.robot_start.x, json::get_number_or(*r, "x", 0));
    MAGPIE_GET(s.robot_start.y, json::get_number_or(*r, "y", 0));
    MAGPIE_GET(s.robot_start.yaw, json::get_number_or(*r, "yaw", 0));
  }
  if (doc.find("light")) {
    double l[3];
    MAGPIE_TRY(json::get_numbers(doc, "light", l, 3));
    const Vec3 d(l[0], l[1], l[2]);
    if (d.norm() < 1e-9) return Error::make(Err::bad_argument, "light direction must not be zero");
    s.light_dir = d.normalized();
  }
  if (const json::Value* f = doc.find("faults")) MAGPIE_TRY(read_faults(*f, s.faults));

  if (inside_floor_box(s.desk.box, Vec2(s.robot_start.x, s.robot_start.y)))
    return Error::make(Err::out_of_range, "robot start (%.2f, %.2f) is inside the desk", s.robot_start.x, s.robot_start.y);
  return s;
}

Result<Scene> load_scene(const std::string& path) {
  auto doc = json::parse_file(path);
  if (!doc) return doc.error();
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash);
  auto s = parse_scene(*doc, dir);
  if (!s) {
    const char* name = slash == std::string::npos ? path.c_str() : path.c_str() + slash + 1;
    return Error::make(s.error().code, "%s: %s", name, s.error().text);
  }
  return s;
}

std::string resolve_mesh_path(const Scene& s) {
  const std::string& m = s.object.mesh;
  if (m.rfind("builtin:", 0) == 0 || m.empty() || m[0] == '/' || s.base_dir.empty()) return m;
  return s.base_dir + "/" + m;
}

std::string scene_to_json(const Scene& s) {
  std::string out;
  json::Writer w(out);
  auto box = [&w](const FloorBox& b) {
    const double c[2] = {b.center.x(), b.center.y()}, z[2] = {b.size.x(), b.size.y()};
    w.begin_object().key("center").numbers(c, 2).key("size").numbers(z, 2).key("yaw").value(b.yaw).key("height").value(b.height).end_object();
  };
  w.begin_object().key("name").value(s.name).key("seed").value(static_cast<long long>(s.seed));
  w.key("room").begin_object().key("walls").begin_array();
  for (const Wall& wall : s.walls) {
    const double a[2] = {wall.a.x(), wall.a.y()}, b[2] = {wall.b.x(), wall.b.y()};
    w.begin_object().key("from").numbers(a, 2).key("to").numbers(b, 2).key("thickness").value(wall.thickness).end_object();
  }
  w.end_array().key("obstacles").begin_array();
  for (const FloorBox& b : s.obstacles) box(b);
  w.end_array().end_object();
  const double dc[2] = {s.desk.box.center.x(), s.desk.box.center.y()}, ds[2] = {s.desk.box.size.x(), s.desk.box.size.y()};
  w.key("desk").begin_object().key("center").numbers(dc, 2).key("size").numbers(ds, 2).key("yaw").value(s.desk.box.yaw)
      .key("height").value(s.desk.box.height).key("texture_seed").value(static_cast<long long>(s.desk.texture_seed)).end_object();
  w.key("object").begin_object().key("mesh").value(s.object.mesh).key("x").value(s.object.x).key("y").value(s.object.y)
      .key("yaw").value(s.object.yaw).key("mass").value(s.object.mass).key("density").value(s.object.density)
      .key("texture_seed").value(static_cast<long long>(s.object.texture_seed)).end_object();
  const double pp[2] = {s.person.position.x(), s.person.position.y()};
  w.key("person").begin_object().key("position").numbers(pp, 2).key("hand_height").value(s.person.hand_height)
      .key("pull").value(s.person.pull).end_object();
  w.key("robot").begin_object().key("x").value(s.robot_start.x).key("y").value(s.robot_start.y).key("yaw").value(s.robot_start.yaw).end_object();
  const double l[3] = {s.light_dir.x(), s.light_dir.y(), s.light_dir.z()};
  w.key("light").numbers(l, 3);
  const SceneFaults& f = s.faults;
  w.key("faults").begin_object().key("camera_drop_every").value(static_cast<long long>(f.camera_drop_every))
      .key("camera_black").value(f.camera_black).key("joint_freeze").value(f.joint_freeze).key("arm_fault").value(f.arm_fault)
      .key("grasp_slip_after_s").value(f.grasp_slip_after_s).key("storage_cutoff_bytes").value(static_cast<long long>(f.storage_cutoff_bytes))
      .key("can_silent_node").value(f.can_silent_node).end_object();
  w.end_object();
  out += '\n';
  return out;
}

// The map the robot is given: the floor plan, the desk and the person -- nothing about the
// object (the mission is told only where it stands).
std::string site_to_json(const Scene& s) {
  std::string out;
  json::Writer w(out);
  auto box = [&w](const FloorBox& b) {
    const double c[2] = {b.center.x(), b.center.y()}, z[2] = {b.size.x(), b.size.y()};
    w.begin_object().key("center").numbers(c, 2).key("size").numbers(z, 2).key("yaw").value(b.yaw).key("height").value(b.height).end_object();
  };
  w.begin_object().key("walls").begin_array();
  for (const Wall& wall : s.walls) {
    const double a[2] = {wall.a.x(), wall.a.y()}, b[2] = {wall.b.x(), wall.b.y()};
    w.begin_object().key("a").numbers(a, 2).key("b").numbers(b, 2).key("thickness").value(wall.thickness).end_object();
  }
  w.end_array().key("boxes").begin_array();
  for (const FloorBox& b : s.obstacles) box(b);
  w.end_array().key("desk");
  box(s.desk.box);
  const double pp[2] = {s.person.position.x(), s.person.position.y()};
  w.key("person").begin_object().key("position").numbers(pp, 2).key("hand_height").value(s.person.hand_height).end_object();
  w.end_object();
  out += '\n';
  return out;
}

}  // namespace magpie::emu
