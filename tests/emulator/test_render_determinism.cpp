// Same scene + seed -> byte-identical frames; noise, blur and a new seed change them.
#include <catch2/catch.hpp>

#include <vector>

#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"

using namespace magpie;

TEST_CASE("rendering is byte-identical for the same seed", "[render]") {
  auto can = mesh::make_builtin("can", 4);
  REQUIRE(can.ok());
  auto scene = emu::make_studio_scene(std::move(*can), 4);
  REQUIRE(scene.ok());
  const auto& s = **scene;
  const Vec3 c = s.object_centre();
  const Pose3 cam = emu::look_at(c + Vec3(0.3, -0.2, 0.25), c);
  std::vector<std::uint8_t> a(640 * 480 * 3), b(a.size()), d(a.size());
  emu::RenderOptions opt;
  opt.noise_seed = 77;
  opt.noise_sigma = 3;
  emu::Renderer r1(emu::kEmulatorBoard.camera), r2(emu::kEmulatorBoard.camera);
  REQUIRE(r1.render(s.view(), cam, a.data(), opt).ok());
  REQUIRE(r2.render(s.view(), cam, b.data(), opt).ok());
  CHECK(a == b);
  // The same renderer again (no state carried between frames).
  REQUIRE(r1.render(s.view(), cam, d.data(), opt).ok());
  CHECK(a == d);

  opt.noise_seed = 78;
  REQUIRE(r1.render(s.view(), cam, d.data(), opt).ok());
  CHECK(a != d);
  // The noise is zero-mean with the asked sigma: compare against the noiseless frame.
  emu::RenderOptions clean = opt;
  clean.noise_sigma = 0;
  std::vector<std::uint8_t> z(a.size());
  REQUIRE(r1.render(s.view(), cam, z.data(), clean).ok());
  double sum = 0, sum2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < z.size(); ++i)
    if (z[i] > 10 && z[i] < 245) {
      const double e = double(d[i]) - z[i];
      sum += e, sum2 += e * e, ++n;
    }
  REQUIRE(n > 100000);
  CHECK(sum / n == Approx(0).margin(0.05));
  CHECK(std::sqrt(sum2 / n) == Approx(std::sqrt(3.0 * 3.0 + 1.0 / 12)).margin(0.1));  // + rounding

  // Motion blur: deterministic too, and different from the sharp frame.
  emu::RenderOptions blur = opt;
  blur.blur_samples = 4;
  blur.blur_from = emu::look_at(c + Vec3(0.31, -0.18, 0.25), c);
  REQUIRE(r1.render(s.view(), cam, a.data(), blur).ok());
  REQUIRE(r2.render(s.view(), cam, b.data(), blur).ok());
  CHECK(a == b);
  CHECK(a != d);
}
