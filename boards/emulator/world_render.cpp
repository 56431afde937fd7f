#include "boards/emulator/world_render.hpp"

#include <algorithm>
#include <cstdio>

#include "boards/emulator/renderer_environment.hpp"

namespace magpie::emu {
namespace {
Pose3 planar(double x, double y, double yaw) {
  Pose3 t = Pose3::Identity();
  t.translate(Vec3(x, y, 0));
  t.rotate(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  return t;
}
constexpr double kWallHeight = 2.4;  // [m]
}  // namespace

Status WorldRender::load(const World& world) {
  const Scene& s = world.scene();
  meshes_.clear();
  assets_.clear();
  instances_.clear();
  std::vector<Pose3> poses;
  meshes_.reserve(3 + s.obstacles.size() + s.walls.size());  // assets point into meshes_
  meshes_.push_back(make_desk_mesh(s.desk.box.size.x(), s.desk.box.size.y(), s.desk.box.height, s.desk.texture_seed));
  poses.push_back(planar(s.desk.box.center.x(), s.desk.box.center.y(), s.desk.box.yaw));
  for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
    const FloorBox& o = s.obstacles[i];
    meshes_.push_back(make_desk_mesh(o.size.x(), o.size.y(), o.height, s.seed + 100 + i));
    poses.push_back(planar(o.center.x(), o.center.y(), o.yaw));
  }
  double x0 = -3, y0 = -3, x1 = 3, y1 = 3;
  if (!s.walls.empty()) {
    x0 = y0 = 1e9;
    x1 = y1 = -1e9;
    for (const Wall& w : s.walls)
      for (const Vec2& p : {w.a, w.b}) {
        x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
        x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
      }
  }
  meshes_.push_back(make_floor_mesh(x0, y0, x1, y1, s.seed + 200));
  poses.push_back(Pose3::Identity());
  for (std::size_t i = 0; i < s.walls.size(); ++i) {
    const Wall& w = s.walls[i];
    meshes_.push_back(make_wall_mesh(w.a.x(), w.a.y(), w.b.x(), w.b.y(), kWallHeight, s.seed + 300 + i));
    poses.push_back(Pose3::Identity());
  }
  auto obj = RenderAsset::make(world.object_mesh());
  if (!obj) return obj.error();
  assets_.reserve(meshes_.size() + 1);
  assets_.push_back(std::move(*obj));
  for (const mesh::Mesh& m : meshes_) {
    auto a = RenderAsset::make(m);
    if (!a) return a.error();
    assets_.push_back(std::move(*a));
  }
  instances_.push_back(RenderInstance{&assets_[0], world.object_pose(), true, true});
  for (std::size_t i = 0; i < meshes_.size(); ++i)
    instances_.push_back(RenderInstance{&assets_[i + 1], poses[i], false, true});
  // The floor and walls are open quads: seen from either side.
  for (std::size_t i = 1 + 1 + s.obstacles.size(); i < instances_.size(); ++i) instances_[i].cull_backfaces = false;
  return {};
}

bool WorldRender::render(const World& world, const Pose3& camera_world, std::uint8_t* rgb, std::uint64_t noise_seed) {
  if (instances_.empty()) return false;
  instances_[0].pose = world.object_pose();
  SceneView view;
  view.instances = instances_;
  view.light_dir = world.scene().light_dir;
  RenderOptions opt;
  opt.noise_seed = noise_seed;
  const Status s = renderer_.render(view, camera_world, rgb, opt);
  if (!s) std::snprintf(error_, sizeof error_, "%s", s.message());
  return s.ok();
}

}  // namespace magpie::emu
