// The wrist camera's view of the world: the renderer (renderer.hpp) over the world's true
// object, the desk, the obstacles, the floor and the walls, from the camera pose given by the
// arm's measured joints and the base's TRUE pose. Meshes and buffers are built at scene load;
// a frame allocates nothing.
#pragma once
#include <memory>
#include <vector>

#include "boards/emulator/renderer.hpp"
#include "boards/emulator/world.hpp"

namespace magpie::emu {

class WorldRender {
 public:
  explicit WorldRender(const CameraModel& cam) : renderer_(cam) {}
  // Rebuilds the room meshes for the world's scene (allocates: scene load only).
  Status load(const World& world);
  // Renders the view from camera_world (camera -> world) into rgb (width*height*3).
  bool render(const World& world, const Pose3& camera_world, std::uint8_t* rgb, std::uint64_t noise_seed);
  const char* last_error() const { return error_; }

 private:
  Renderer renderer_;
  std::vector<mesh::Mesh> meshes_;          // room: desk, obstacles, floor, walls
  std::vector<RenderAsset> assets_;         // [0] the object, then parallel to meshes_
  std::vector<RenderInstance> instances_;   // [0] the object (pose set per frame)
  char error_[120] = {};
};

}  // namespace magpie::emu
