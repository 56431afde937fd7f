// The modeling pipeline as the firmware's background job: frames rendered by the emulator's
// camera model are fed while the scheduler steps the job in its 3 ms slices; the model must
// come out on the true box, and the console's `model status|export` must report it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include "algo/mesh/builtin_objects.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"
#include "firmware/firmware.hpp"

using namespace magpie;

namespace {

// Distance from p (box frame) to the surface of an axis-aligned box [lo, hi].
double box_surface_distance(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  Vec3 out = (lo - p).cwiseMax(p - hi).cwiseMax(Vec3::Zero());
  if (out.norm() > 0) return out.norm();
  Vec3 in = (p - lo).cwiseMin(hi - p);
  return in.minCoeff();
}

}  // namespace

TEST_CASE("firmware modeling job: frames fed during the run, 3 ms slices, model on the true box, console status/export",
          "[model][firmware]") {
  emu::EmulatorBoard board(emu::EmulatorOptions{1, false, "test-tmp/model-job"});
  fw::Firmware fw(board);
  REQUIRE(fw.init().ok());
  fw.freeze();

  auto box = mesh::make_builtin("box", 3);
  REQUIRE(box.ok());
  auto scene = emu::make_studio_scene(std::move(*box), 3);
  REQUIRE(scene.ok());
  const emu::StudioScene& S = **scene;
  const CameraModel& cam = emu::kEmulatorBoard.camera;
  emu::Renderer renderer(cam);

  fw::ModelingJob& job = fw.modeling();
  fw::ModelingConfig cfg;
  cfg.K = model::Intrinsics{cam.fx, cam.fy, cam.cx, cam.cy};
  cfg.width = cam.width;
  cfg.height = cam.height;
  cfg.max_frames = 40;
  cfg.segment = true;  // keep what stands on the desk near the box
  cfg.object = S.object_centre();
  if (std::getenv("T_KNOWN")) cfg.poses = model::PoseMode::known;
  REQUIRE(job.start(cfg).ok());
  REQUIRE(fw.start_job(&job).ok());

  // One ring at 0.3 m, 30 deg elevation, 9 deg apart; priors off by ~2 mm and ~0.3 deg.
  const Vec3 target = S.object_centre();
  std::mt19937 rng(7);
  const double noise = std::getenv("T_NONOISE") ? 0.0 : 1.0;
  std::normal_distribution<double> mm(0, 0.002 * noise + 1e-12), rad(0, noise * 0.3 * M_PI / 180 + 1e-12);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(cam.width * cam.height * 3));
  const int views = 40;
  for (int i = 0; i < views; ++i) {
    const double az = 2 * M_PI * i / views, el = 30 * M_PI / 180;
    const Vec3 eye = target + 0.3 * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const Pose3 cam_world = emu::look_at(eye, target);
    emu::RenderOptions ro;
    ro.noise_seed = static_cast<std::uint64_t>(i + 1);
    REQUIRE(renderer.render(S.view(), cam_world, rgb.data(), ro).ok());
    const Mat3 R = (Eigen::AngleAxisd(rad(rng), Vec3::UnitX()) * Eigen::AngleAxisd(rad(rng), Vec3::UnitY())).toRotationMatrix() *
                   cam_world.linear().transpose();
    const Vec3 t = -cam_world.linear().transpose() * cam_world.translation() + Vec3(mm(rng), mm(rng), mm(rng));
    REQUIRE(job.add_frame(rgb.data(), cam.width, cam.height, R, t).ok());
    for (int k = 0; k < 20; ++k) fw.tick();  // the arm moves to the next view meanwhile
  }
  REQUIRE(job.finish_capture().ok());
  CHECK(job.add_frame(rgb.data(), cam.width, cam.height, Mat3::Identity(), Vec3::Zero()).code() == Err::busy);
  for (int k = 0; k < 100000 && fw.job_running(); ++k) fw.tick();
  REQUIRE_FALSE(fw.job_running());
  INFO(job.error().text);
  REQUIRE(job.done());

  const model::ModelSummary& s = job.model()->summary();
  CHECK(s.registered == views);
  // Tracking and matching come in bounded units (the wall-clock lateness they give on a shared
  // machine is printed, and measured in the bench): no unit handles more than a chunk of points,
  // a strip (or one pyramid level) of pixels, or a chunk of descriptor rows against one frame.
  WARN("worst lateness " << s.max_late_us << " us in " << model::stage_name(s.max_late_stage) << "; largest unit "
                         << s.max_unit_points << " points, " << s.max_unit_pixels << " pixels, " << s.max_unit_compares
                         << " descriptor comparisons");
  CHECK(s.max_unit_points <= 4000);
  CHECK(s.max_unit_pixels <= static_cast<long>(cam.width) * cam.height);
  CHECK(s.max_unit_compares <= 192L * 2500);
  CHECK(job.arena_high_water() <= job.arena_capacity());
  // The desk is segmented away. The emulator's desk gives few dense points here (too few for a
  // plane: the radius crop is then used), so only the result is checked: nothing kept lies on it.
  WARN("desk plane " << (s.segment.plane_found ? "found" : "not found") << ", normal z " << s.segment.normal.z()
                     << ", plane inliers " << s.segment.plane_inliers << ", removed " << s.segment.removed);
  if (s.segment.plane_found) CHECK(s.segment.normal.z() > 0.99);
  long on_desk = 0;
  for (const auto& p : job.points()) on_desk += p.z < S.table_z + 0.002;
  INFO("kept " << s.segment.kept << ", on the desk " << on_desk);
  CHECK(on_desk <= s.segment.kept / 100);

  // Points above the desk lie on the true box surface.
  const mesh::Mesh& m = S.meshes[0];
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  for (const auto& v : m.vertices) lo = lo.cwiseMin(v.cast<double>()), hi = hi.cwiseMax(v.cast<double>());
  const Pose3 world_to_box = S.object_pose.inverse(Eigen::Isometry);
  std::vector<double> d;
  for (const auto& p : job.points()) {
    if (p.z < S.table_z + 0.005) continue;
    const Vec3 q = world_to_box * Vec3(p.x, p.y, p.z);
    if ((q - (lo + hi) / 2).cwiseAbs().maxCoeff() > 0.12) continue;  // far background
    d.push_back(box_surface_distance(q, lo, hi));
  }
  REQUIRE(d.size() > 2000);
  std::sort(d.begin(), d.end());
  const double median = d[d.size() / 2], p90 = d[d.size() * 9 / 10];
  WARN("box points " << d.size() << " median " << median * 1000 << " mm p90 " << p90 * 1000 << " mm");
  CHECK(median < 0.001);  // issue 4: median <= 1 mm, p90 <= 3 mm (measured 0.32 / 1.69 mm)
  CHECK(p90 < 0.003);

  void* ctx = nullptr;
  const fw::Command* c = fw.dispatcher().find("model", &ctx);
  REQUIRE(c != nullptr);
  fw::Args a;
  a.verb = "model";
  a.v[0] = "status";
  a.n = 1;
  fw::Reply out;
  fw::Pending later;
  REQUIRE(c->fn(ctx, a, out, later).ok());
  CHECK(std::string(out.summary_text()).find("stage=done frames=40 registered=40") != std::string::npos);
  a.v[0] = "export";
  a.v[1] = "model-test.ply";
  a.n = 2;
  out.clear();
  REQUIRE(c->fn(ctx, a, out, later).ok());
  CHECK(board.storage().exists("model-test.ply"));
  // Not over the object library's files, nor as anything but a .ply.
  for (const char* bad : {"library.json", "lib-obj1.ply", "model.txt"}) {
    a.v[1] = bad;
    CHECK(c->fn(ctx, a, out, later).code() == Err::bad_argument);
    CHECK_FALSE(board.storage().exists(bad));
  }
  a.v[0] = "bogus";
  CHECK(c->fn(ctx, a, out, later).code() == Err::bad_argument);
}
