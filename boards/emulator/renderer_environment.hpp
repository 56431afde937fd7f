// The room around the object as textured meshes for the renderer: a desk (a box whose top
// carries a wood texture), a tiled floor and walls. Built once at scene load. Large surfaces
// are split into tiles so the renderer's per-triangle mip choice stays close to right.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "algo/mesh/mesh.hpp"
#include "boards/emulator/renderer.hpp"

namespace magpie::emu {

// Desk in its own frame: top face at z = height, centred on x = y = 0, legs not modelled
// (a solid block down to the floor, which is what the robot's collision model sees too).
mesh::Mesh make_desk_mesh(double size_x, double size_y, double height, std::uint64_t seed);

// Floor z = 0 over [x0, x1] x [y0, y1], one texture repeat per `tile` metres; faces up.
mesh::Mesh make_floor_mesh(double x0, double y0, double x1, double y1, std::uint64_t seed, double tile = 0.5);

// A vertical wall from (ax, ay) to (bx, by), 0..height; faces the side to the left of a->b
// (seen from above), i.e. the room when walls run counter-clockwise around it.
mesh::Mesh make_wall_mesh(double ax, double ay, double bx, double by, double height, std::uint64_t seed);

// A ready-to-render room with one object standing on the desk: what `magpie render --object`
// and the render bench draw until a scene file says otherwise. The object is centred on the
// desk top at the world origin (x = y = 0), standing on its lowest vertex.
struct StudioScene {
  static constexpr double kDeskHeight = 0.72;  // [m]
  std::vector<mesh::Mesh> meshes;              // [0] object, [1] desk, [2] floor, [3..6] walls
  std::vector<RenderAsset> assets;             // parallel to meshes (points into them)
  std::vector<RenderInstance> instances;       // parallel to meshes; [0] is_object
  Pose3 object_pose = Pose3::Identity();       // object mesh -> world
  double table_z = kDeskHeight;
  Vec3 object_centre() const;                  // centre of the placed object's bounds
  SceneView view() const { return SceneView{.instances = instances}; }
};
// Heap-held because assets point into meshes: the scene must not move.
Result<std::unique_ptr<StudioScene>> make_studio_scene(mesh::Mesh object, std::uint64_t seed);

}  // namespace magpie::emu
