// Benchmark of issue 4 (modeling) on the real Middlebury temple images: poses from images alone
// (--poses none), compared with the ground truth after a similarity alignment, plus timing on
// one core and the modeling arena's high-water mark. Prints one table with the targets beside
// the measured figures. Data: ../shared/data/middlebury relative to the source tree (or
// $MAGPIE_DATA).
//
// When `colmap` is on PATH (it is not a project dependency) the same images also go through
// COLMAP (single PINHOLE camera from the par file, intrinsics held fixed, exhaustive matching,
// CPU, 2 threads, in a temporary folder); its poses are judged by the same evaluate_poses and
// its row printed beside ours with the speed ratio. --no-colmap skips it.
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>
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

// Accuracy of poses (registered where `use`) against the par file's truth.
Result<PoseEval> judge(const std::vector<ViewPose>& truth, const std::vector<Mat3>& eR, const std::vector<Vec3>& et,
                       const std::vector<bool>& use) {
  std::vector<Mat3> tR;
  std::vector<Vec3> tt;
  for (const ViewPose& v : truth) tR.push_back(v.R), tt.push_back(v.t);
  return evaluate_poses(eR, et, tR, tt, use);
}

Row run(const std::string& folder, const std::vector<ViewPose>* views, bool dense, double slice_ms) {
  Row row;
  row.name = folder;
  std::string dir = data_dir() + "/middlebury/" + folder;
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
  if (const char* e = std::getenv("BENCH_BA_TOL")) cfg.sfm.ba_rel_tolerance = std::atof(e);
  if (const char* e = std::getenv("BENCH_RANSAC_MIN_UNITS")) cfg.match.ransac_min_units = std::atoi(e);
  if (const char* e = std::getenv("BENCH_RANSAC_METHOD")) cfg.match.ransac_method = std::atoi(e);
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
  std::vector<Mat3> eR;
  std::vector<Vec3> et;
  std::vector<bool> use;
  for (int f = 0; f < job.frames(); ++f) {
    bool r = job.registered(f);
    eR.push_back(r ? job.camera(f).R : Mat3::Identity());
    et.push_back(r ? job.camera(f).t : Vec3::Zero());
    use.push_back(r);
  }
  auto ev = judge(*views, eR, et, use);
  if (ev) {
    row.rot = ev->median_rot_deg;
    row.centre = ev->median_centre_pct;
  }
  std::fprintf(stderr, "[%s] rms %.3f px, max rot %.3f deg, max centre %.3f%%\n", folder.c_str(), s.rms_px,
               ev ? ev->max_rot_deg : -1, ev ? ev->max_centre_pct : -1);
  return row;
}

bool on_path(const std::string& exe) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::stringstream ss(path);
  std::string d;
  while (std::getline(ss, d, ':')) {
    std::error_code ec;
    const auto p = std::filesystem::path(d.empty() ? "." : d) / exe;
    if (std::filesystem::is_regular_file(p, ec) &&
        (std::filesystem::status(p, ec).permissions() & std::filesystem::perms::others_exec) != std::filesystem::perms::none)
      return true;
  }
  return false;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// COLMAP's images.txt: per image "ID QW QX QY QZ TX TY TZ CAMERA_ID NAME" (x_cam = R X + t),
// then a line of its 2-D points. Poses by image name.
struct ColmapPose {
  std::string name;
  Mat3 R;
  Vec3 t;
};
std::vector<ColmapPose> read_colmap_images(const std::string& file) {
  std::vector<ColmapPose> out;
  std::ifstream in(file);
  std::string line;
  bool points_line = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (points_line) {
      points_line = false;
      continue;
    }
    std::istringstream ls(line);
    long id, cam;
    double qw, qx, qy, qz, tx, ty, tz;
    ColmapPose p;
    if (!(ls >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> cam >> p.name)) continue;
    p.R = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    p.t = Vec3(tx, ty, tz);
    out.push_back(p);
    points_line = true;
  }
  return out;
}

struct ColmapRow {
  bool ran = false;
  std::string note;  // why it did not run or failed
  int views = 0, registered = 0;
  double rot = 0, centre = 0, seconds = 0;
};

// COLMAP on the same images, as the issue measured it: one PINHOLE camera with the par file's
// intrinsics held fixed, exhaustive matching, CPU, 2 threads; the largest model it makes.
ColmapRow run_colmap(const std::string& folder, const std::vector<ViewPose>& views) {
  ColmapRow row;
  row.views = static_cast<int>(views.size());
  const std::string images = data_dir() + "/middlebury/" + folder;
  char tmpl[] = "/tmp/bench_model_colmap_XXXXXX";
  if (!mkdtemp(tmpl)) {
    row.note = "cannot make a temporary folder";
    return row;
  }
  const std::string work = tmpl, db = work + "/database.db", log = work + "/colmap.log";
  {
    std::ofstream list(work + "/images.txt");
    for (const ViewPose& v : views) list << v.name << "\n";
  }
  const Mat3& K = views[0].K;
  char params[160];
  std::snprintf(params, sizeof params, "%.6f,%.6f,%.6f,%.6f", K(0, 0), K(1, 1), K(0, 2), K(1, 2));
  std::filesystem::create_directories(work + "/sparse");
  const std::string tail = " >>" + quoted(log) + " 2>&1";
  const std::vector<std::string> steps = {
      "colmap feature_extractor --database_path " + quoted(db) + " --image_path " + quoted(images) +
          " --image_list_path " + quoted(work + "/images.txt") +
          " --ImageReader.camera_model PINHOLE --ImageReader.single_camera 1 --ImageReader.camera_params " + params +
          " --SiftExtraction.num_threads 2 --SiftExtraction.use_gpu 0",
      "colmap exhaustive_matcher --database_path " + quoted(db) + " --SiftMatching.num_threads 2 --SiftMatching.use_gpu 0",
      "colmap mapper --database_path " + quoted(db) + " --image_path " + quoted(images) + " --output_path " +
          quoted(work + "/sparse") +
          " --Mapper.num_threads 2 --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0"
          " --Mapper.ba_refine_extra_params 0"};
  const auto t0 = std::chrono::steady_clock::now();
  for (const std::string& cmd : steps)
    if (std::system((cmd + tail).c_str()) != 0) {
      row.note = "colmap failed (log: " + log + ")";
      return row;
    }
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.ran = true;
  std::vector<ColmapPose> best;
  std::error_code ec;
  for (const auto& model : std::filesystem::directory_iterator(work + "/sparse", ec)) {
    const std::string txt = model.path().string() + "_txt";
    std::filesystem::create_directories(txt);
    if (std::system(("colmap model_converter --input_path " + quoted(model.path().string()) + " --output_path " +
                     quoted(txt) + " --output_type TXT" + tail).c_str()) != 0)
      continue;
    auto poses = read_colmap_images(txt + "/images.txt");
    if (poses.size() > best.size()) best = std::move(poses);
  }
  std::vector<Mat3> eR(views.size(), Mat3::Identity());
  std::vector<Vec3> et(views.size(), Vec3::Zero());
  std::vector<bool> use(views.size(), false);
  for (const ColmapPose& p : best)
    for (std::size_t i = 0; i < views.size(); ++i)
      if (views[i].name == p.name) eR[i] = p.R, et[i] = p.t, use[i] = true;
  row.registered = static_cast<int>(std::count(use.begin(), use.end(), true));
  if (row.registered < 3) {
    row.note = "colmap registered " + std::to_string(row.registered) + " views";
    return row;
  }
  if (auto ev = judge(views, eR, et, use)) row.rot = ev->median_rot_deg, row.centre = ev->median_centre_pct;
  std::filesystem::remove_all(work, ec);
  return row;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

const char* verdict(bool met) { return met ? "met" : "MISSED"; }

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // the one-core figure
  // Options: --sparse-only (poses, no dense points), --only templeRing|templeSparseRing,
  // --slice-ms MS (step in slices as the firmware does; prints the worst lateness),
  // --runs N (our time is the median of N runs; the machine is shared), --no-colmap.
  bool dense = true, colmap = true;
  std::string only;
  double slice_ms = 0;
  int runs = 1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--sparse-only") dense = false;
    if (a == "--no-colmap") colmap = false;
    if (a == "--only" && i + 1 < argc) only = argv[++i];
    if (a == "--slice-ms" && i + 1 < argc) slice_ms = std::atof(argv[++i]);
    if (a == "--runs" && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
  }
  const bool have_colmap = colmap && on_path("colmap");
  struct Set {
    const char* folder;
    const char* par;
  };
  struct Result2 {
    Row ours;
    std::vector<double> times, sfm_times;
    ColmapRow theirs;
  };
  std::vector<Result2> results;
  // The sparse ring first: measured, its SIFT stage runs ~3x slower (3 -> 10 s) in a process that
  // has just run the 47-view ring, while the ring's figures do not depend on the order.
  for (const Set& set : {Set{"templeSparseRing", "templeSR_par.txt"}, Set{"templeRing", "templeR_par.txt"}}) {
    if (!only.empty() && only != set.folder) continue;
    Result2 r;
    const std::string dir = data_dir() + "/middlebury/" + set.folder;
    auto views = read_par(dir + "/" + set.par);
    if (!views) {
      r.ours.name = set.folder;
      r.ours.error = std::string("data missing: ") + views.error().text;
      results.push_back(r);
      continue;
    }
    for (int k = 0; k < runs; ++k) {
      Row row = run(set.folder, &*views, dense, slice_ms);
      r.times.push_back(row.seconds);
      r.sfm_times.push_back(row.sfm_seconds);
      if (k == 0) r.ours = row;
    }
    r.ours.seconds = median(r.times);
    r.ours.sfm_seconds = median(r.sfm_times);
    if (have_colmap) {
      std::fprintf(stderr, "[%s] running colmap ...\n", set.folder);
      r.theirs = run_colmap(set.folder, *views);
    }
    results.push_back(r);
  }
  std::printf("\nbench_model  (issue 4; --poses none, K from the par file, 1 thread; time = median of %d run%s)\n", runs,
              runs == 1 ? "" : "s");
  std::printf("%-17s %-7s %9s %10s %10s %8s %8s %9s %8s %6s\n", "dataset", "who", "reg", "rot med", "centre", "time", "sfm",
              "points", "arena", "rms");
  for (const Result2& res : results) {
    const Row& r = res.ours;
    if (!r.error.empty() && r.registered == 0) {
      std::printf("%-17s %-7s FAILED: %s\n", r.name.c_str(), "magpie", r.error.c_str());
    } else {
      std::printf("%-17s %-7s %4d/%-4d %8.3f° %9.3f%% %7.2fs %7.2fs %9ld %6.1fMi %6.3f\n", r.name.c_str(), "magpie",
                  r.registered, r.views, r.rot, r.centre, r.seconds, r.sfm_seconds, r.points, r.high_water_mib, r.rms);
      if (res.times.size() > 1) {
        std::printf("%-17s %-7s runs:", "", "");
        for (double t : res.times) std::printf(" %.2fs", t);
        std::printf("\n");
      }
    }
    const ColmapRow& c = res.theirs;
    if (!have_colmap) {
      std::printf("%-17s %-7s skipped (%s)\n", "", "colmap", colmap ? "colmap not on PATH" : "--no-colmap");
    } else if (!c.ran || !c.note.empty()) {
      std::printf("%-17s %-7s FAILED: %s\n", "", "colmap", c.note.c_str());
    } else {
      std::printf("%-17s %-7s %4d/%-4d %8.3f° %9.3f%% %7.2fs   (COLMAP 3.8, 2 threads; %.1fx our time)\n", "", "colmap",
                  c.registered, c.views, c.rot, c.centre, c.seconds, r.seconds > 0 ? c.seconds / r.seconds : 0);
    }
  }
  // Targets (issue 4), each judged on the measured figures.
  for (const Result2& res : results) {
    const Row& r = res.ours;
    const bool ok = r.error.empty() || r.registered > 0;
    if (r.name == "templeRing") {
      const double colmap_s = res.theirs.ran && res.theirs.note.empty() ? res.theirs.seconds : 83.0;
      std::printf("target templeRing: 47/47 %s (%d/%d), rot <= 0.2° %s (%.3f°), centre <= 0.25%% %s (%.3f%%), "
                  "time <= COLMAP/10 = %.1f s %s (%.2f s%s)\n",
                  verdict(ok && r.registered == 47), r.registered, r.views, verdict(ok && r.rot <= 0.2), r.rot,
                  verdict(ok && r.centre <= 0.25), r.centre, colmap_s / 10, verdict(ok && r.seconds * 10 <= colmap_s),
                  r.seconds, res.theirs.ran && res.theirs.note.empty() ? ", COLMAP measured now" : ", COLMAP 83 s from the issue");
    } else {
      std::printf("target templeSparseRing: >= 14/16 %s (%d/%d), rot <= 0.5° %s (%.3f°)  [COLMAP in the issue: 13/16, 0.32°, 11 s]\n",
                  verdict(ok && r.registered >= 14), r.registered, r.views, verdict(ok && r.rot <= 0.5), r.rot);
    }
    std::printf("target %s arena <= 64 MiB: %s (%.1f MiB)\n", r.name.c_str(), verdict(ok && r.high_water_mib <= 64),
                r.high_water_mib);
  }
  return 0;
}
