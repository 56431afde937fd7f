// The control loop while the robot models an object (issue 4: "the control loop keeps its
// 200 Hz with no control-task overrun meanwhile"). The firmware on the emulator board with its
// task table, its scheduler and its streaming modeling job, the stopwatch on the thread's CPU
// clock (task and slice times are the firmware's real compute, without what a shared host's
// other processes take; `--wall` for the wall clock): 134 rendered views (the modeling bench's rings and
// arm-like priors) are fed to the job as the arm brings them, 20 ticks (0.1 s) apart, then the
// job runs to its end. Per object: ticks, ticks longer than the 5 ms tick (the next tick's
// tasks then start late), the longest tick, and the control tasks' overruns (ran past their
// budget) and slips (ran a tick or more late), judged against no overrun and no slip.
//
// Options: --only NAME (substring), --views N (134), --gap TICKS (20), --wall.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/renderer.hpp"
#include "firmware/firmware.hpp"
#include "tools/bench/rendered_model.hpp"

using namespace magpie;

namespace {

struct LoopRun {
  Status status;
  std::uint64_t ticks = 0, long_ticks = 0;
  std::uint32_t loop_max_us = 0;
  std::uint32_t overruns = 0, slips = 0;  // over the task table
  std::string worst;                       // the task with the most overruns + slips, and its figures
  double job_s = 0;                        // the job's slices, summed
  int registered = 0;
  long points = 0;
};

// The task table's figures after the run (overruns, slips, the worst task's line).
void collect(const fw::Scheduler& s, LoopRun& out) {
  out.ticks = s.ticks();
  out.long_ticks = s.long_ticks();
  out.loop_max_us = s.loop_max_us();
  out.job_s = static_cast<double>(s.job_us()) * 1e-6;
  std::uint32_t worst = 0;
  for (std::size_t i = 0; i < s.tasks().size(); ++i) {
    const fw::TaskStats& t = s.stats(i);
    out.overruns += t.overruns;
    out.slips += t.slips;
    if (t.overruns + t.slips > worst) {
      worst = t.overruns + t.slips;
      char text[128];
      std::snprintf(text, sizeof text, "%s %u overruns %u slips in %u runs, max %u us of %u", s.tasks()[i].name, t.overruns,
                    t.slips, t.runs, t.max_us, s.tasks()[i].budget_us);
      out.worst = text;
    }
  }
}

emu::EmulatorOptions board_options(bool wall, const std::string& storage) {
  emu::EmulatorOptions opt;
  opt.storage_root = storage;
  opt.stopwatch = wall ? emu::Stopwatch::wall : emu::Stopwatch::thread;
  return opt;
}

// The emulator board and the firmware on it, initialised and frozen (status() says if not).
struct Rig {
  emu::EmulatorBoard board;
  fw::Firmware fw;
  Status init_status;
  explicit Rig(const emu::EmulatorOptions& opt) : board(opt), fw(board), init_status(fw.init()) {
    if (init_status) fw.freeze();
  }
};

// The same firmware with no job for as many ticks: what the host alone does to the task times.
LoopRun run_idle(std::uint64_t ticks, bool wall, const std::string& storage) {
  LoopRun out;
  Rig rig(board_options(wall, storage));
  if (!rig.init_status) return out.status = rig.init_status, out;
  fw::Firmware& fw = rig.fw;
  fw.scheduler().reset_stats();
  for (std::uint64_t k = 0; k < ticks; ++k) fw.tick();
  collect(fw.scheduler(), out);
  return out;
}

LoopRun run(const emu::StudioScene& S, int views, int gap, bool wall, const std::string& storage) {
  LoopRun out;
  Rig rig(board_options(wall, storage));
  if (!rig.init_status) return out.status = rig.init_status, out;
  fw::Firmware& fw = rig.fw;
  const CameraModel& cam = emu::kEmulatorBoard.camera;
  fw::ModelingJob& job = fw.modeling();
  fw::ModelingConfig cfg;
  cfg.K = model::Intrinsics{cam.fx, cam.fy, cam.cx, cam.cy};
  cfg.width = cam.width;
  cfg.height = cam.height;
  cfg.max_frames = views;
  cfg.segment = true;
  cfg.object = S.object_centre();
  if (Status s = job.start(cfg); !s) return out.status = s, out;
  if (Status s = fw.start_job(&job); !s) return out.status = s, out;
  rendered::CaptureSpec capture;
  capture.views = views;
  const std::vector<Pose3> poses = rendered::ring_capture(S.object_centre(), capture);
  const std::vector<rendered::Prior> priors = rendered::perturbed_priors(poses, capture);
  emu::Renderer renderer(cam);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(cam.width) * cam.height * 3);
  fw.scheduler().reset_stats();
  for (int i = 0; i < views; ++i) {
    emu::RenderOptions ro;
    ro.noise_seed = capture.seed * 1000003ull + static_cast<std::uint64_t>(i);
    if (Status s = renderer.render(S.view(), poses[static_cast<std::size_t>(i)], rgb.data(), ro); !s) return out.status = s, out;
    const rendered::Prior& p = priors[static_cast<std::size_t>(i)];
    if (Status s = job.add_frame(rgb.data(), cam.width, cam.height, p.R, p.t); !s) return out.status = s, out;
    for (int k = 0; k < gap; ++k) fw.tick();  // the arm moves to the next view meanwhile
  }
  if (Status s = job.finish_capture(); !s) return out.status = s, out;
  for (long k = 0; k < 2000000 && fw.job_running(); ++k) fw.tick();
  if (!job.done()) {
    out.status = job.failed() ? Status(job.error()) : Status(Error::make(Err::timeout, "the job did not finish"));
    return out;
  }
  collect(fw.scheduler(), out);
  out.registered = job.model()->summary().registered;
  out.points = static_cast<long>(job.points().size());
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string only;
  int views = 134, gap = 20;
  bool wall = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--only" && i + 1 < argc) only = argv[++i];
    else if (a == "--views" && i + 1 < argc) views = std::atoi(argv[++i]);
    else if (a == "--gap" && i + 1 < argc) gap = std::atoi(argv[++i]);
    else if (a == "--wall") wall = true;
    else {
      std::fprintf(stderr, "usage: bench_loop [--only NAME] [--views N] [--gap TICKS] [--wall]\n");
      return 2;
    }
  }
  if (views < 2 || gap < 1) {
    std::fprintf(stderr, "bench_loop: --views >= 2 and --gap >= 1\n");
    return 2;
  }
  cv::setNumThreads(1);  // the one-core figure
  const std::vector<std::string> objects = rendered::bench_objects();
  std::error_code ec;
  const std::string storage = (std::filesystem::temp_directory_path(ec) / "magpie-bench-loop").string();

  std::printf("bench_loop (issue 4): the firmware's 200 Hz loop with the modeling job, %d views %d ticks apart, %s stopwatch\n",
              views, gap, wall ? "wall" : "thread-CPU");
  std::printf("%-22s %7s %10s %8s %9s %6s %9s  %s\n", "object", "ticks", "long ticks", "max ms", "overruns", "slips",
              "job s", "model");
  int rows = 0, missed = 0, slipped = 0;
  std::uint64_t ticks = 0, long_ticks = 0, overruns = 0;
  for (const std::string& obj : objects) {
    const std::string name = obj.rfind("builtin:", 0) == 0 ? obj : std::filesystem::path(obj).filename().string();
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    cv::setRNGSeed(1);
    auto scene = rendered::load_scene(obj, 1);
    if (!scene) {
      std::printf("%-22s  %s\n", name.c_str(), scene.error().text);
      ++rows, ++missed;
      continue;
    }
    const LoopRun r = run(**scene, views, gap, wall, storage);
    ++rows;
    if (!r.status) {
      std::printf("%-22s  failed: %s\n", name.c_str(), r.status.error().text);
      ++missed;
      continue;
    }
    const bool ok = r.overruns == 0 && r.slips == 0;
    missed += !ok;
    slipped += r.slips > 0;
    ticks += r.ticks, long_ticks += r.long_ticks, overruns += r.overruns;
    std::printf("%-22s %7llu %5llu %4.1f%% %8.2f %9u %6u %9.2f  %d registered, %ld points %s%s\n", name.c_str(),
                static_cast<unsigned long long>(r.ticks), static_cast<unsigned long long>(r.long_ticks),
                100.0 * static_cast<double>(r.long_ticks) / static_cast<double>(std::max<std::uint64_t>(1, r.ticks)),
                r.loop_max_us * 1e-3, r.overruns, r.slips, r.job_s, r.registered, r.points, ok ? "met" : "MISSED: ",
                ok ? "" : r.worst.c_str());
  }
  const LoopRun idle = run_idle(ticks, wall, storage);
  if (!idle.status) {
    std::printf("idle firmware: %s\n", idle.status.error().text);
    return 1;
  }
  std::printf("%-22s %7llu %5llu %4.1f%% %8.2f %9u %6u %9s  %s\n", "idle (no job)", static_cast<unsigned long long>(idle.ticks),
              static_cast<unsigned long long>(idle.long_ticks),
              100.0 * static_cast<double>(idle.long_ticks) / static_cast<double>(std::max<std::uint64_t>(1, idle.ticks)),
              idle.loop_max_us * 1e-3, idle.overruns, idle.slips, "-", idle.worst.empty() ? "" : idle.worst.c_str());
  std::printf("target: the 200 Hz kept while modeling (no task a tick or more late): %d of %d objects %s\n", rows - slipped,
              rows, slipped ? "MISSED" : "met");
  std::printf("target: no control-task overrun while modeling: %d of %d objects %s (%llu overruns in %llu ticks; the idle\n"
              "  firmware on this host over as many ticks: %u; ticks longer than the tick: %llu with the job, %llu idle)\n",
              rows - missed, rows, missed ? "MISSED" : "met", static_cast<unsigned long long>(overruns),
              static_cast<unsigned long long>(ticks), idle.overruns, static_cast<unsigned long long>(long_ticks),
              static_cast<unsigned long long>(idle.long_ticks));
  return 0;
}
