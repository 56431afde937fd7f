// Renderer exactness on a hand-built scene: texture orientation, shading, exposure, depth,
// culling and near-plane clipping.
#include <catch2/catch.hpp>

#include <vector>

#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"

using namespace magpie;

namespace {

// A 0.4 m square facing the camera at z = 1 (camera at the world origin looking along +z,
// image y down), textured with a 2x2 image: red | green over blue | white.
mesh::Mesh pattern_quad() {
  mesh::Mesh m;
  m.name = "pattern";
  m.vertices = {{-0.2f, -0.2f, 1}, {-0.2f, 0.2f, 1}, {0.2f, 0.2f, 1}, {0.2f, -0.2f, 1}};  // TL BL BR TR in the image
  m.uvs = {{0, 1}, {0, 0}, {1, 0}, {1, 1}};  // OBJ v up: image top row of the texture at v = 1
  m.faces = {{0, 1, 2}, {0, 2, 3}};           // counter-clockwise seen from the camera
  m.face_uvs = m.faces;
  m.texture.width = m.texture.height = 2;
  m.texture.channels = 3;
  m.texture.pixels = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  return m;
}

struct Frame {
  std::vector<std::uint8_t> rgb = std::vector<std::uint8_t>(640 * 480 * 3);
  const std::uint8_t* at(int x, int y) const { return &rgb[3 * (static_cast<std::size_t>(y) * 640 + x)]; }
};

}  // namespace

TEST_CASE("a textured quad renders its pattern the right way up at the projected pixels", "[render]") {
  const mesh::Mesh quad = pattern_quad();
  auto asset = emu::RenderAsset::make(quad);
  REQUIRE(asset.ok());
  const emu::RenderInstance inst{.asset = &*asset};
  emu::SceneView view{.instances = {&inst, 1}};
  view.light_dir = Vec3(0, 0, -1);  // from the camera: shade = ambient + diffuse = 1
  view.ambient = 0.25f;
  view.diffuse = 0.75f;
  emu::Renderer r(emu::kEmulatorBoard.camera);
  emu::RenderOptions opt;
  opt.noise_sigma = 0;
  Frame f;
  REQUIRE(r.render(view, Pose3::Identity(), f.rgb.data(), opt).ok());

  // Quadrant centres at +-0.1 m: pixel = c +- 615 * 0.1.
  const int xl = 258, xr = 381, yt = 178, yb = 301;
  auto expect = [&](int x, int y, int R, int G, int B) {
    INFO("pixel " << x << "," << y);
    CHECK(int(f.at(x, y)[0]) == Approx(R).margin(1));
    CHECK(int(f.at(x, y)[1]) == Approx(G).margin(1));
    CHECK(int(f.at(x, y)[2]) == Approx(B).margin(1));
  };
  expect(xl, yt, 255, 0, 0);      // top left: red
  expect(xr, yt, 0, 255, 0);      // top right: green
  expect(xl, yb, 0, 0, 255);      // bottom left: blue
  expect(xr, yb, 255, 255, 255);  // bottom right: white
  expect(10, 10, view.sky[0], view.sky[1], view.sky[2]);
  // Edges of the quad land at c +- 123 pixels.
  CHECK(r.instance_ids()[240 * 640 + 197] == 1);
  CHECK(r.instance_ids()[240 * 640 + 195] == 0);
  CHECK(r.depth()[240 * 640 + 320] == Approx(1.0f).epsilon(1e-5));

  SECTION("exposure scales the radiance") {
    opt.exposure = 0.5f;
    REQUIRE(r.render(view, Pose3::Identity(), f.rgb.data(), opt).ok());
    expect(xl, yt, 128, 0, 0);
  }
  SECTION("a light from behind leaves only the ambient term") {
    view.light_dir = Vec3(0, 0, 1);
    REQUIRE(r.render(view, Pose3::Identity(), f.rgb.data(), opt).ok());
    expect(xr, yb, 64, 64, 64);
  }
  SECTION("seen from behind, a culled quad disappears") {
    const Pose3 behind = emu::look_at(Vec3(0, 0, 2), Vec3(0, 0, 1));
    REQUIRE(r.render(view, behind, f.rgb.data(), opt).ok());
    CHECK(r.instance_ids()[240 * 640 + 320] == 0);
  }
}

TEST_CASE("a floor running under and behind the camera is clipped at the near plane without cracks", "[render]") {
  const mesh::Mesh floor = emu::make_floor_mesh(-50, -50, 50, 50, 1, 1.0);
  auto asset = emu::RenderAsset::make(floor);
  REQUIRE(asset.ok());
  const emu::RenderInstance inst{.asset = &*asset, .is_object = false};
  const emu::SceneView view{.instances = {&inst, 1}};
  emu::Renderer r(emu::kEmulatorBoard.camera);
  Frame f;
  // Level camera 0.3 m above the floor: everything below the horizon row (cy) is floor.
  const Pose3 cam = emu::look_at(Vec3(0.2, 0.1, 0.3), Vec3(5.2, 0.1, 0.3));
  REQUIRE(r.render(view, cam, f.rgb.data(), {}).ok());
  int holes = 0, above = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const bool hit = r.instance_ids()[y * 640 + x] == 1;
      if (y >= 250 && !hit) ++holes;  // 0.3 m at 50 m is 3.7 px below the horizon
      if (y < 239 && hit) ++above;
    }
  CHECK(holes == 0);
  CHECK(above == 0);
  // Straight down at the foot of the camera the floor is 0.3 m away along the view ray.
  const Pose3 down = emu::look_at(Vec3(0.2, 0.1, 0.3), Vec3(0.2, 0.1, 0.0), Vec3(1, 0, 0));
  REQUIRE(r.render(view, down, f.rgb.data(), {}).ok());
  CHECK(r.depth()[240 * 640 + 320] == Approx(0.3f).epsilon(1e-4));
}

TEST_CASE("an untextured mesh renders in its flat colour, and bad input is refused", "[render]") {
  mesh::Mesh quad = pattern_quad();
  quad.texture = {};
  quad.color = {100, 150, 200};
  auto asset = emu::RenderAsset::make(quad);
  REQUIRE(asset.ok());
  const emu::RenderInstance inst{.asset = &*asset};
  emu::SceneView view{.instances = {&inst, 1}, .light_dir = Vec3(0, 0, -1), .ambient = 0.2f, .diffuse = 0.8f};
  emu::Renderer r(emu::kEmulatorBoard.camera);
  emu::RenderOptions opt;
  opt.noise_sigma = 0;
  opt.background_black = true;
  Frame f;
  REQUIRE(r.render(view, Pose3::Identity(), f.rgb.data(), opt).ok());
  CHECK(f.at(320, 240)[0] == 100);
  CHECK(f.at(320, 240)[2] == 200);
  CHECK(f.at(5, 5)[0] == 0);
  CHECK(r.render(view, Pose3::Identity(), nullptr, opt).code() == Err::bad_argument);
  emu::Renderer tiny(emu::kEmulatorBoard.camera, 3);
  CHECK(tiny.render(view, Pose3::Identity(), f.rgb.data(), opt).code() == Err::pool_exhausted);
}
