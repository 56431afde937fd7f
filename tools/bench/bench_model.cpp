// Benchmark of issue 4 (modeling) on the real Middlebury temple images: poses from images alone
// (--poses none), compared with the ground truth after a similarity alignment, plus timing on
// one core and the modeling arena's high-water mark. Prints one table with the targets beside
// the measured figures. Data: ../shared/data/middlebury relative to the source tree (or
// $MAGPIE_DATA).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "algo/model/model_job.hpp"
#include "algo/model/par_file.hpp"
#include "algo/model/pose_eval.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

std::string data_dir() {
  if (const char* e = std::getenv("MAGPIE_DATA"); e && *e) return e;
  return std::string(MAGPIE_SOURCE_DIR) + "/../shared/data";
}

std::uint64_t now_us(const void*) {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

struct Row {
  std::string name;
  bool ran = false;
  std::string error;
  int views = 0, registered = 0;
  double rot = 0, centre = 0, seconds = 0, sfm_seconds = 0;
  long points = 0;
  double high_water_mib = 0;
  double rms = 0;
};

Row run(const std::string& folder, const std::string& par, bool dense, double slice_ms) {
  Row row;
  row.name = folder;
  std::string dir = data_dir() + "/middlebury/" + folder;
  auto views = read_par(dir + "/" + par);
  if (!views) {
    row.error = std::string("data missing: ") + views.error().text;
    return row;
  }
  std::vector<std::string> names;
  for (const auto& v : *views) names.push_back(v.name);
  FolderSource src(dir, names);
  ModelConfig cfg;
  const Mat3& K = (*views)[0].K;
  cfg.K = Intrinsics{K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  cfg.poses = PoseMode::none;
  cfg.tracker.sequential = false;  // the Middlebury files are not in ring order
  if (const char* e = std::getenv("BENCH_RATIO")) cfg.match.ratio = std::strtof(e, nullptr);
  if (const char* e = std::getenv("BENCH_FEATURES")) cfg.tracker.max_features = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MINDIST")) cfg.tracker.min_distance = std::atof(e);
  if (const char* e = std::getenv("BENCH_HUBER")) cfg.sfm.huber_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_MAXREPROJ")) cfg.sfm.max_reproj_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_PNP")) cfg.sfm.min_pnp_inliers = std::atoi(e);
  cfg.dense_enabled = dense;
  std::vector<std::uint8_t> buf(64u << 20);
  Arena arena("modeling", buf.data(), buf.size());
  cv::setRNGSeed(1);
  ModelJob job(src, arena, cfg);
  auto t0 = std::chrono::steady_clock::now();
  StepState st = StepState::running;
  long slices = 0;
  if (slice_ms > 0) {
    // The firmware's way: short slices; the worst lateness past a deadline is the figure.
    while (st == StepState::running) {
      st = job.step(Budget{now_us, nullptr, now_us(nullptr) + static_cast<std::uint64_t>(slice_ms * 1000)});
      ++slices;
    }
  } else {
    st = job.step(Budget{now_us, nullptr, ~0ull});
  }
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.ran = true;
  row.views = static_cast<int>(views->size());
  const ModelSummary& s = job.summary();
  row.high_water_mib = static_cast<double>(s.arena_high_water) / (1 << 20);
  for (int i = 0; i <= static_cast<int>(Stage::refine); ++i) row.sfm_seconds += s.stage_us[i] * 1e-6;
  std::fprintf(stderr, "[%s] stages(s):", folder.c_str());
  for (int i = 0; i < kStages - 2; ++i) std::fprintf(stderr, " %s %.3f", stage_name(static_cast<Stage>(i)), s.stage_us[i] * 1e-6);
  if (slice_ms > 0)
    std::fprintf(stderr, " | %ld slices of %.1f ms, worst lateness %.2f ms in %s", slices, slice_ms, s.max_late_us * 1e-3,
                 stage_name(s.max_late_stage));
  std::fprintf(stderr, " | features %ld (median %d) tracks %d sparse %d pairs %d loop %d matches %d\n", s.features,
               s.median_features, s.tracks, s.sparse_points, s.pairs_matched, s.loop_pairs, s.matches);
  if (st != StepState::done) {
    row.error = job.error().text;
    return row;
  }
  row.registered = s.registered;
  row.points = s.dense_points;
  row.rms = s.rms_px;
  std::vector<Mat3> eR, tR;
  std::vector<Vec3> et, tt;
  std::vector<bool> use;
  for (int f = 0; f < job.frames(); ++f) {
    bool r = job.registered(f);
    eR.push_back(r ? job.camera(f).R : Mat3::Identity());
    et.push_back(r ? job.camera(f).t : Vec3::Zero());
    tR.push_back((*views)[static_cast<std::size_t>(f)].R);
    tt.push_back((*views)[static_cast<std::size_t>(f)].t);
    use.push_back(r);
  }
  auto ev = evaluate_poses(eR, et, tR, tt, use);
  if (ev) {
    row.rot = ev->median_rot_deg;
    row.centre = ev->median_centre_pct;
  }
  std::fprintf(stderr, "[%s] rms %.3f px, max rot %.3f deg, max centre %.3f%%\n", folder.c_str(), s.rms_px,
               ev ? ev->max_rot_deg : -1, ev ? ev->max_centre_pct : -1);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // the one-core figure
  // Options: --sparse-only (poses, no dense points), --only templeRing|templeSparseRing,
  // --slice-ms MS (step in slices as the firmware does; prints the worst lateness).
  bool dense = true;
  std::string only;
  double slice_ms = 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--sparse-only") dense = false;
    if (a == "--only" && i + 1 < argc) only = argv[++i];
    if (a == "--slice-ms" && i + 1 < argc) slice_ms = std::atof(argv[++i]);
  }
  std::vector<Row> rows;
  if (only.empty() || only == "templeRing") rows.push_back(run("templeRing", "templeR_par.txt", dense, slice_ms));
  if (only.empty() || only == "templeSparseRing") rows.push_back(run("templeSparseRing", "templeSR_par.txt", dense, slice_ms));
  std::printf("\nbench_model  (issue 4; --poses none, K from the par file, 1 thread)\n");
  std::printf("%-17s %9s %10s %10s %8s %8s %9s %8s %6s\n", "dataset", "reg", "rot med", "centre", "time", "sfm", "points", "arena", "rms");
  for (const Row& r : rows) {
    if (!r.error.empty() && r.registered == 0) {
      std::printf("%-17s FAILED: %s\n", r.name.c_str(), r.error.c_str());
      continue;
    }
    std::printf("%-17s %4d/%-4d %8.3f° %9.3f%% %7.2fs %7.2fs %9ld %6.1fMi %6.3f\n", r.name.c_str(), r.registered, r.views,
                r.rot, r.centre, r.seconds, r.sfm_seconds, r.points, r.high_water_mib, r.rms);
  }
  std::printf("targets: templeRing 47/47, rot <= 0.2°, centre <= 0.25%% radius, <= 8.3 s (10x COLMAP 83 s);\n"
              "         templeSparseRing >= 14/16, rot <= 0.5° (COLMAP 13/16, 0.32°, 11 s); arena <= 64 MiB\n");
  return 0;
}
