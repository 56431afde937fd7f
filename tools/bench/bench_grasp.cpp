// Grasp planning benchmark, the paper's Fig. 4 columns (voxels, candidates, time with the
// hierarchy, time exhaustive, ratio) plus the optimality gap, the planning arena's high-water
// and the emulator's verdict on the top grasp against the TRUE mesh. Times are this thread's
// CPU time (one core), model building included, PLY/OBJ loading excluded.
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mesh.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/grasp_physics.hpp"

using namespace magpie;

namespace {

std::uint64_t cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}

struct Run {
  double ms = 0;
  std::size_t high_water = 0;
  std::unique_ptr<grasp::PlanJob> job = std::make_unique<grasp::PlanJob>();
  std::vector<unsigned char> mem;
  bool ok = false;
};

void plan(Run& r, const std::vector<pc::OrientedPoint>& pts, double mass, bool exhaustive, double manip_ref,
          int repeats) {
  const auto& bd = emu::kEmulatorBoard;
  r.mem.assign(bd.memory.arenas[3].bytes, 0);  // "planning"
  double best = 1e30;
  for (int k = 0; k < repeats; ++k) {
    Arena arena("planning", r.mem.data(), r.mem.size());
    grasp::PlanRequest req;
    req.voxel.voxel = bd.voxel_size;
    req.voxel.table_z = 0.4;
    req.voxel.mass = mass;
    req.planner.exhaustive = exhaustive;
    req.planner.manip_ref = manip_ref;
    r.job = std::make_unique<grasp::PlanJob>();
    const std::uint64_t t0 = cpu_us();
    Status s = r.job->start(pts, req, {&bd.arm, &bd.gripper, &bd.base}, arena);
    if (!s) {
      std::printf("  error: %s\n", s.message());
      return;
    }
    while (r.job->step(Budget::unlimited()) == StepState::running) {
    }
    best = std::min(best, (cpu_us() - t0) / 1000.0);
    r.high_water = arena.high_water();
  }
  r.ms = best;
  r.ok = true;
}

struct Object {
  std::string name;
  mesh::Mesh mesh;
  double mass;
};

}  // namespace

int main() {
  const auto& bd = emu::kEmulatorBoard;
  const double manip_ref = grasp::reference_manipulability(bd.arm);
  std::vector<Object> objects;
  const char* ycb[][2] = {{"003_cracker_box", "0.411"}, {"005_tomato_soup_can", "0.349"},
                          {"006_mustard_bottle", "0.603"}, {"010_potted_meat_can", "0.370"},
                          {"011_banana", "0.066"},      {"013_apple", "0.068"},
                          {"035_power_drill", "0.895"}};
  for (const auto& y : ycb) {
    const std::string path = std::string(MAGPIE_SOURCE_DIR) + "/../shared/data/ycb/" + y[0] + "/textured.obj";
    auto m = mesh::load_obj(path);
    if (!m) {
      std::printf("SKIPPED %s: %s\n", y[0], m.error().text);
      continue;
    }
    objects.push_back({y[0], std::move(*m), std::atof(y[1])});
  }
  for (const char* b : {"box", "can", "bottle"}) {
    auto m = mesh::make_builtin(b, 1);
    if (m) objects.push_back({std::string("builtin:") + b, std::move(*m), 0.3});
  }
  objects.push_back({"builtin:wide_box_200mm", mesh::make_box(Eigen::Vector3f(0.2f, 0.2f, 0.1f), 1, false), 1.0});

  std::printf("| object | A | B | C | candidates | hier ms | exh ms | ratio | F hier | F exh | gap %% | arena KiB | top grasp on true mesh |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Object& o : objects) {
    grasp::SampleParams sp;
    sp.at = Vec3(0.8, 0.0, 0.4);
    sp.seed = 11;
    const auto pts = grasp::sample_mesh(o.mesh, sp);
    Run h, e;
    plan(h, pts, o.mass, false, manip_ref, 3);
    plan(e, pts, o.mass, true, manip_ref, 1);
    if (!h.ok || !e.ok) continue;
    const auto gh = h.job->planner().grasps(), ge = e.job->planner().grasps();
    const double fh = gh.empty() ? 0 : gh[0].F, fe = ge.empty() ? 0 : ge[0].F;
    std::string verdict = "no grasp";
    if (!gh.empty()) {
      Eigen::Vector3f lo = o.mesh.vertices[0], hi = o.mesh.vertices[0];
      for (const auto& v : o.mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
      Pose3 obj = Pose3::Identity();
      obj.translation() = sp.at - Vec3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
      emu::HandPose hp{gh[0].center, gh[0].approach, gh[0].closing};
      const emu::GraspVerdict v = emu::judge_grasp(o.mesh, obj, hp, bd.gripper, o.mass);
      verdict = std::string(v.holds ? "holds" : "FAILS") + " (" + emu::grasp_reason_name(v.reason) + ")";
    }
    const auto& mdl = h.job->model();
    const auto& hi = h.job->hierarchy();
    std::printf("| %s | %zu | %d | %d | %d / %d | %.1f | %.1f | %.1f | %.4f | %.4f | %.2f | %zu | %s |\n", o.name.c_str(),
                mdl.voxels.size(), hi.kept_b, hi.kept_c, h.job->planner().stats().candidates,
                e.job->planner().stats().candidates, h.ms, e.ms, h.ms > 0 ? e.ms / h.ms : 0.0, fh, fe,
                fe > 0 ? 100.0 * (fh - fe) / fe : 0.0, std::max(h.high_water, e.high_water) / 1024, verdict.c_str());
    std::fflush(stdout);
  }
  std::printf("\ncandidates = hierarchical / exhaustive geometric candidates; times: best of 3 (hier), 1 (exh)\n");
  return 0;
}
