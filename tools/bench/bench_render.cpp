// Render bench: a 640x480 frame of a 16k-triangle textured YCB scan on the textured desk,
// with floor and walls, single-threaded. Target (issue 3): <= 15 ms per frame.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"

using namespace magpie;

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::max(1, std::atoi(argv[1])) : 60;
  const char* env = std::getenv("MAGPIE_DATA");
  const std::string data = env && *env ? env : std::string(MAGPIE_SOURCE_DIR) + "/../shared/data";
  const std::string obj = data + "/ycb/003_cracker_box/textured.obj";
  auto m = mesh::load_obj(obj);
  if (!m) {
    std::printf("bench_render: SKIPPED, cannot load %s: %s\n", obj.c_str(), m.error().text);
    return 1;
  }
  const std::size_t faces = m->faces.size();
  auto scene = emu::make_studio_scene(std::move(*m), 1);
  if (!scene) {
    std::printf("bench_render: scene failed: %s\n", scene.error().text);
    return 1;
  }
  const auto& s = **scene;
  emu::Renderer r(emu::kEmulatorBoard.camera);
  std::vector<std::uint8_t> rgb(640 * 480 * 3);
  const Vec3 c = s.object_centre();
  auto run = [&](const emu::RenderOptions& opt, const char* label) {
    // Thread CPU time beside wall time: the build machines are shared, and wall time there
    // includes waiting for other processes.
    auto cpu_ms = [] {
      timespec ts{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
      return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
    };
    std::vector<double> ms, cpu;
    for (int i = 0; i < frames; ++i) {
      const double az = 2 * kPi * i / frames;
      const Pose3 cam = emu::look_at(c + 0.45 * Vec3(std::cos(0.5) * std::cos(az), std::cos(0.5) * std::sin(az), std::sin(0.5)), c);
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = cpu_ms();
      if (!r.render(s.view(), cam, rgb.data(), opt)) return 1;
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      cpu.push_back(cpu_ms() - c0);
    }
    std::sort(ms.begin(), ms.end());
    std::sort(cpu.begin(), cpu.end());
    const double med = ms[ms.size() / 2], cpu_med = cpu[cpu.size() / 2];
    std::printf("bench_render %-26s wall median %6.2f ms p90 %6.2f | cpu median %6.2f ms  (%d frames; target <= 15 ms: %s)\n",
                label, med, ms[ms.size() * 9 / 10], cpu_med, frames, med <= 15.0 ? "MET" : "MISSED");
    return 0;
  };
  std::printf("bench_render: %s, %zu triangles, texture %dx%d, desk+floor+walls, 640x480, radius 0.45 m\n", obj.c_str(), faces,
              s.meshes[0].texture.width, s.meshes[0].texture.height);
  emu::RenderOptions opt;
  int rc = run(opt, "scene + noise");
  opt.background_black = true;
  rc |= run(opt, "black background + noise");
  return rc;
}
