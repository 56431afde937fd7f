#include "boards/emulator/renderer_environment.hpp"

#include <algorithm>
#include <cmath>

#include "algo/mesh/procedural_texture.hpp"

namespace magpie::emu {
namespace {

// Adds a planar grid nu x nv over corner + s*eu + t*ev (s, t in [0, 1]), counter-clockwise
// seen from the side eu x ev points to; uv = (uv0 + s*uv_span.x, uv0 + t*uv_span.y).
void add_grid(mesh::Mesh& m, const Eigen::Vector3f& corner, const Eigen::Vector3f& eu, const Eigen::Vector3f& ev, int nu,
              int nv, const Eigen::Vector2f& uv0, const Eigen::Vector2f& uv_span) {
  const auto base = static_cast<std::int32_t>(m.vertices.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const float s = static_cast<float>(i) / nu, t = static_cast<float>(j) / nv;
      m.vertices.push_back(corner + s * eu + t * ev);
      m.uvs.emplace_back(uv0.x() + s * uv_span.x(), uv0.y() + t * uv_span.y());
    }
  auto id = [&](int i, int j) { return base + j * (nu + 1) + i; };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      m.face_uvs.push_back(m.faces[m.faces.size() - 2]);
      m.face_uvs.push_back(m.faces.back());
    }
}

int tiles(double length, double tile) { return std::max(1, static_cast<int>(std::ceil(length / tile))); }

}  // namespace

mesh::Mesh make_desk_mesh(double size_x, double size_y, double height, std::uint64_t seed) {
  mesh::Mesh m;
  m.name = "desk";
  m.texture = mesh::make_wood_texture(1024, seed);
  const float hx = static_cast<float>(size_x / 2), hy = static_cast<float>(size_y / 2), h = static_cast<float>(height);
  const float sx = static_cast<float>(size_x), sy = static_cast<float>(size_y);
  // Top: one wood texture over the whole top, split 8 x 4 for the mip choice.
  add_grid(m, {-hx, -hy, h}, {sx, 0, 0}, {0, sy, 0}, 8, 4, {0, 0}, {1, 1});
  // Sides (the wood's edge grain: a thin strip of the same texture), outward.
  const float strip = 0.1f;
  add_grid(m, {-hx, -hy, 0}, {sx, 0, 0}, {0, 0, h}, 4, 2, {0, 0}, {1, strip});
  add_grid(m, {hx, hy, 0}, {-sx, 0, 0}, {0, 0, h}, 4, 2, {0, 0.3f}, {1, strip});
  add_grid(m, {hx, -hy, 0}, {0, sy, 0}, {0, 0, h}, 2, 2, {0, 0.6f}, {1, strip});
  add_grid(m, {-hx, hy, 0}, {0, -sy, 0}, {0, 0, h}, 2, 2, {0, 0.8f}, {1, strip});
  return m;
}

mesh::Mesh make_floor_mesh(double x0, double y0, double x1, double y1, std::uint64_t seed, double tile) {
  mesh::Mesh m;
  m.name = "floor";
  m.texture = mesh::make_tile_texture(256, seed);
  const int nu = tiles(x1 - x0, tile), nv = tiles(y1 - y0, tile);
  add_grid(m, {static_cast<float>(x0), static_cast<float>(y0), 0}, {static_cast<float>(x1 - x0), 0, 0},
           {0, static_cast<float>(y1 - y0), 0}, nu, nv, {0, 0},
           {static_cast<float>((x1 - x0) / tile), static_cast<float>((y1 - y0) / tile)});
  return m;
}

mesh::Mesh make_wall_mesh(double ax, double ay, double bx, double by, double height, std::uint64_t seed) {
  mesh::Mesh m;
  m.name = "wall";
  m.texture = mesh::make_plaster_texture(256, seed);
  const double len = std::hypot(bx - ax, by - ay);
  const double tile = 1.0;
  // eu = b - a, ev = up: eu x ev points to the right of a->b; run from b to a to face left.
  add_grid(m, {static_cast<float>(bx), static_cast<float>(by), 0},
           {static_cast<float>(ax - bx), static_cast<float>(ay - by), 0}, {0, 0, static_cast<float>(height)},
           tiles(len, tile), tiles(height, tile), {0, 0},
           {static_cast<float>(len / tile), static_cast<float>(height / tile)});
  return m;
}

Vec3 StudioScene::object_centre() const { return mesh::bounds(meshes[0], object_pose).centre().cast<double>(); }

Result<std::unique_ptr<StudioScene>> make_studio_scene(mesh::Mesh object, std::uint64_t seed) {
  auto s = std::make_unique<StudioScene>();
  const double room = 3.0;  // half-size of the square room [m]
  s->meshes.reserve(7);
  s->meshes.push_back(std::move(object));
  s->meshes.push_back(make_desk_mesh(1.2, 0.7, s->table_z, seed + 11));
  s->meshes.push_back(make_floor_mesh(-room, -room, room, room, seed + 12));
  const double c[4][2] = {{-room, -room}, {room, -room}, {room, room}, {-room, room}};
  for (int i = 0; i < 4; ++i)
    s->meshes.push_back(make_wall_mesh(c[i][0], c[i][1], c[(i + 1) % 4][0], c[(i + 1) % 4][1], 2.5, seed + 13 + i));
  // Stand the object on the desk by its lowest vertex, centred over the origin.
  const mesh::Aabb b = mesh::bounds(s->meshes[0]);
  s->object_pose.translation() = Vec3(-b.centre().x(), -b.centre().y(), s->table_z - b.lo.z());
  s->assets.reserve(s->meshes.size());
  for (std::size_t i = 0; i < s->meshes.size(); ++i) {
    auto a = RenderAsset::make(s->meshes[i]);
    if (!a) return a.error();
    s->assets.push_back(std::move(*a));
  }
  for (std::size_t i = 0; i < s->meshes.size(); ++i) {
    RenderInstance inst;
    inst.asset = &s->assets[i];
    inst.pose = i == 0 ? s->object_pose : Pose3::Identity();
    inst.is_object = i == 0;
    s->instances.push_back(inst);
  }
  return s;
}

}  // namespace magpie::emu
