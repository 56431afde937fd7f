// magpie plan --model model.ply [--voxel 0.005] [--table-z Z] [--scene FILE] [--exhaustive]
//             [--deadline-ms N] [--mass KG] [--png FILE] --out grasps.json
// Reads an oriented-point PLY, plans grasps with the board's arm, gripper and base, writes the
// ranked grasps as JSON. time_ms is planning only (loading and writing excluded), measured on
// this thread's CPU clock. Exit 0 also when nothing can be grasped (empty list + reason);
// bad input -> "error:<code> <text>" on stderr and exit 2.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>

#include "algo/core/json.hpp"
#include "algo/grasp/grasp_json.hpp"
#include "algo/grasp/render.hpp"
#include "algo/pointcloud/ply_io.hpp"
#include "firmware/cli.hpp"
#include "hal/board.hpp"

namespace magpie::cli {
namespace {

int fail(const Error& e) {
  std::fprintf(stderr, "error:%d %s\n", static_cast<int>(e.code), e.text);
  return 2;
}

std::uint64_t cpu_now_us(const void*) {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}

Result<double> parse_double(const char* flag, const char* s) {
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || !std::isfinite(v))
    return Error::make(Err::bad_argument, "%s: '%s' is not a number", flag, s);
  return v;
}

// Scene file (JSON): {"desk_edge_x": X, "floor_z": Z, "clearance": C, "obstacles": [[x, y, r], ...]}
Status read_scene(const std::string& path, grasp::Scene& scene) {
  auto doc = json::parse_file(path);
  if (!doc) return doc.error();
  MAGPIE_TRY(json::check_keys(*doc, {"desk_edge_x", "floor_z", "clearance", "obstacles"}, path.c_str()));
  auto edge = json::get_number(*doc, "desk_edge_x");
  if (!edge) return edge.error();
  scene.desk_edge_x = *edge;
  auto floor = json::get_number_or(*doc, "floor_z", 0.0);
  if (!floor) return floor.error();
  scene.floor_z = *floor;
  auto clearance = json::get_number_or(*doc, "clearance", scene.clearance);
  if (!clearance) return clearance.error();
  scene.clearance = *clearance;
  if (const json::Value* obs = doc->find("obstacles")) {
    if (!obs->is_array() || obs->size() > scene.obstacles.size())
      return Error::make(Err::bad_argument, "%s: obstacles must be an array of at most %zu [x, y, r]", path.c_str(),
                         scene.obstacles.size());
    for (const json::Value& o : obs->items) {
      if (!o.is_array() || o.size() != 3 || !o.items[0].is_number() || !o.items[1].is_number() ||
          !o.items[2].is_number())
        return Error::make(Err::bad_argument, "%s line %d: an obstacle is [x, y, r]", path.c_str(), o.line);
      scene.obstacles[scene.obstacle_count++] = {o.items[0].number, o.items[1].number, o.items[2].number};
    }
  }
  return ok_status();
}

const char* kUsage =
    "usage: magpie plan --model model.ply [--voxel 0.005] [--table-z Z] [--scene FILE] [--exhaustive]\n"
    "                   [--deadline-ms N] [--mass KG] [--png FILE] --out grasps.json\n";

}  // namespace

int plan_main(const hal::BoardDesc& board, int argc, char** argv) {
  std::string model_path, out_path, scene_path, png_path;
  grasp::PlanRequest req;
  req.voxel.voxel = board.voxel_size;
  req.planner.approach_margin = board.approach_margin;
  bool have_table = false;
  double deadline_ms = 0;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    auto need = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)flag;
      return argv[++i];
    };
    auto number = [&](const char* flag, double& dst) -> Status {
      const char* v = need(flag);
      if (!v) return Error::make(Err::bad_argument, "%s needs a value", flag);
      auto r = parse_double(flag, v);
      if (!r) return r.error();
      dst = *r;
      return ok_status();
    };
    Status s;
    if (!std::strcmp(a, "--model") || !std::strcmp(a, "--out") || !std::strcmp(a, "--scene") ||
        !std::strcmp(a, "--png")) {
      const char* v = need(a);
      if (!v) return fail(Error::make(Err::bad_argument, "%s needs a value", a));
      (!std::strcmp(a, "--model") ? model_path : !std::strcmp(a, "--out") ? out_path
                                               : !std::strcmp(a, "--scene") ? scene_path
                                                                            : png_path) = v;
    } else if (!std::strcmp(a, "--voxel")) {
      s = number(a, req.voxel.voxel);
    } else if (!std::strcmp(a, "--table-z")) {
      s = number(a, req.voxel.table_z);
      have_table = true;
    } else if (!std::strcmp(a, "--mass")) {
      s = number(a, req.voxel.mass);
      if (s && !(req.voxel.mass > 0)) s = Error::make(Err::out_of_range, "--mass must be > 0");
    } else if (!std::strcmp(a, "--deadline-ms")) {
      s = number(a, deadline_ms);
      if (s && !(deadline_ms > 0)) s = Error::make(Err::out_of_range, "--deadline-ms must be > 0");
    } else if (!std::strcmp(a, "--exhaustive")) {
      req.planner.exhaustive = true;
    } else if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      s = Error::make(Err::bad_argument, "unknown option '%s'", a);
    }
    if (!s) {
      std::fputs(kUsage, stderr);
      return fail(s.error());
    }
  }
  if (model_path.empty() || out_path.empty()) {
    std::fputs(kUsage, stderr);
    return fail(Error::make(Err::bad_argument, "--model and --out are required"));
  }
  if (!scene_path.empty()) {
    if (Status s = read_scene(scene_path, req.scene); !s) return fail(s.error());
    req.default_scene = false;
  }

  auto cloud = pc::read_ply(model_path);
  if (!cloud) return fail(cloud.error());
  if (cloud->points.empty()) return fail(Error::make(Err::bad_argument, "%s: no points", model_path.c_str()));
  if (!cloud->has_normals)
    return fail(Error::make(Err::bad_argument, "%s: points have no normals (nx ny nz)", model_path.c_str()));
  if (!have_table) {  // the desk is where the model stops
    float lo = cloud->points[0].z;
    for (const auto& p : cloud->points) lo = std::min(lo, p.z);
    req.voxel.table_z = lo;
  }

  // The planning arena, sized by the board.
  std::size_t arena_bytes = 16u << 20;
  for (int i = 0; i < board.memory.arena_count; ++i)
    if (!std::strcmp(board.memory.arenas[i].name, "planning")) arena_bytes = board.memory.arenas[i].bytes;
  std::unique_ptr<unsigned char[]> buffer(new unsigned char[arena_bytes]);
  Arena arena("planning", buffer.get(), arena_bytes);
  req.planner.manip_ref = grasp::reference_manipulability(board.arm);  // board constant, not timed

  auto job = std::make_unique<grasp::PlanJob>();
  const std::uint64_t t0 = cpu_now_us(nullptr);
  if (Status s = job->start(cloud->points, req, {&board.arm, &board.gripper, &board.base}, arena); !s)
    return fail(s.error());
  Budget budget;
  if (deadline_ms > 0) {
    budget.now = cpu_now_us;
    budget.deadline_us = t0 + static_cast<std::uint64_t>(deadline_ms * 1000);
  }
  if (job->step(budget) == StepState::running) job->planner().mark_cut();
  const double time_ms = (cpu_now_us(nullptr) - t0) / 1000.0;

  const std::string text = grasp::grasps_to_json(*job, board.gripper, time_ms);
  std::FILE* f = std::fopen(out_path.c_str(), "wb");
  if (!f) return fail(Error::make(Err::io, "cannot create '%s'", out_path.c_str()));
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !wrote) return fail(Error::make(Err::io, "write failed on '%s'", out_path.c_str()));
  if (!png_path.empty()) {
    if (Status s = img::write_png(png_path, grasp::render_plan(*job, board.gripper)); !s) return fail(s.error());
  }
  const auto& st = job->planner().stats();
  std::fprintf(stderr, "# plan: %zu voxels, %d candidates, %zu grasps in %.1f ms%s; arena '%s' high-water %zu of %zu B\n",
               job->model().voxels.size(), st.candidates, job->planner().grasps().size(), time_ms,
               st.cut ? " (cut by the deadline)" : "", arena.name(), arena.high_water(), arena.capacity());
  return 0;
}

}  // namespace magpie::cli
