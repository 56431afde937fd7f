// The wrist camera's software renderer: pinhole projection with the board's CameraModel,
// z-buffer, perspective-correct bilinear texturing (per-triangle mip level), Lambert + ambient
// shading, then exposure, optional motion blur and Gaussian sensor noise.
//
// How the world uses it:
//   1. At scene load (may allocate): RenderAsset::make(mesh) for each mesh -- the object, the
//      desk, floor and walls (renderer_environment.hpp builds those as textured meshes).
//   2. Once: Renderer r(kEmulatorBoard.camera); every buffer is allocated here.
//   3. Per frame (no heap allocation): fill a SceneView {span of RenderInstance{asset, pose
//      mesh->world, is_object}, light} and call
//        r.render(view, camera_pose_world, out_rgb, options)
//      camera_pose_world maps camera coordinates (x right, y down, z forward) into the world,
//      i.e. x_world = T * x_cam; out_rgb is caller-owned width*height*3 bytes, row-major RGB.
//   Same inputs and options.noise_seed -> byte-identical images (single-threaded, no clock).
//   options.background_black draws only is_object instances on black (datasets, tests).
//   After render(): depth() (metres along the optical axis, +infinity where nothing) and
//   instance_ids() (index into view.instances + 1, 0 where nothing) for silhouette tests.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/mesh/mesh.hpp"

namespace magpie::emu {

// A mesh prepared for drawing: its texture's mip chain and crease-aware corner normals.
// Holds a pointer to the mesh, which must outlive it.
class RenderAsset {
 public:
  static Result<RenderAsset> make(const mesh::Mesh& m);
  const mesh::Mesh& mesh() const { return *mesh_; }
  int mip_levels() const { return 1 + static_cast<int>(mips_.size()); }
  const img::Image8& mip(int level) const { return level == 0 ? mesh_->texture : mips_[level - 1]; }
  // Three normals per face (mesh frame): smooth across gentle edges, the face's own across
  // creases sharper than 45 degrees, so a box stays a box and a can stays round.
  const std::vector<Eigen::Vector3f>& corner_normals() const { return corner_normals_; }

 private:
  const mesh::Mesh* mesh_ = nullptr;
  std::vector<img::Image8> mips_;  // level 1.. (level 0 is the mesh's own texture)
  std::vector<Eigen::Vector3f> corner_normals_;
};

struct RenderInstance {
  const RenderAsset* asset = nullptr;
  Pose3 pose = Pose3::Identity();  // mesh -> world
  bool is_object = true;           // false for desk, floor, walls: left out on a black background
  bool cull_backfaces = true;      // closed meshes; open quads seen from both sides set false
};

struct SceneView {
  std::span<const RenderInstance> instances;
  Vec3 light_dir{0.3, -0.4, 0.87};  // world direction TOWARDS the light (normalised inside)
  float ambient = 0.35f;
  float diffuse = 0.75f;
  std::array<std::uint8_t, 3> sky{40, 44, 52};  // where no surface is hit (scene background)
};

struct RenderOptions {
  bool background_black = false;
  std::uint64_t noise_seed = 1;
  float noise_sigma = 2.0f;  // grey levels (0..255) of Gaussian noise per channel; 0 = none
  float exposure = 1.0f;     // gain on the shaded radiance before 8-bit saturation
  int blur_samples = 1;      // > 1: average that many views from blur_from to the camera pose
  Pose3 blur_from = Pose3::Identity();  // camera pose when the shutter opened
};

class Renderer {
 public:
  // max_vertices bounds one mesh (a YCB scan has ~8.5k); larger meshes get pool_exhausted.
  explicit Renderer(const CameraModel& camera, std::size_t max_vertices = 1u << 18);

  Status render(const SceneView& view, const Pose3& camera_pose_world, std::uint8_t* out_rgb,
                const RenderOptions& options = {});

  const CameraModel& camera() const { return cam_; }
  std::span<const float> depth() const { return zbuf_; }
  std::span<const std::uint16_t> instance_ids() const { return ids_; }

  static constexpr float kNear = 0.02f;  // [m] near clipping plane

 private:
  struct ClipVertex {
    Eigen::Vector3f p;  // camera frame
    float u, v, shade;
  };
  void render_once(const SceneView& view, const Pose3& camera_pose_world, bool background_black);
  void draw_instance(const RenderInstance& inst, std::uint16_t id, const Pose3& world_to_cam, const Eigen::Vector3f& light_world,
                     const SceneView& view);
  void raster(const ClipVertex* v, const RenderAsset& asset, bool textured, std::uint16_t id);
  void finish(std::uint8_t* out, const RenderOptions& o, float scale, const float* background, bool blurred) const;

  CameraModel cam_;
  int w_, h_;
  std::vector<float> zbuf_;         // z [m] of the nearest surface (+inf = empty), last view
  std::vector<std::uint16_t> ids_;  // instance id + 1 of the last view
  std::vector<float> frame_;        // shaded RGB of one view, 0..255 scale; valid where ids_ != 0
  std::vector<float> accum_;        // sum over motion-blur sub-views
  std::vector<Eigen::Vector3f> cam_vertices_;
  std::vector<float> gauss_;        // 65536 standard-normal quantiles (noise lookup)
};

// Camera pose (camera -> world) at `eye` looking at `target`, image y down along -up.
Pose3 look_at(const Vec3& eye, const Vec3& target, const Vec3& up = Vec3(0, 0, 1));

}  // namespace magpie::emu
