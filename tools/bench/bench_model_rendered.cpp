// Modeling on rendered objects, judged from the TRUE mesh (issue 4): every YCB scan in the
// shared data and the built-in textured objects, standing on the emulator's desk, seen by
// 134 (and 60) wrist-camera views on three rings at 0.3 m, fed to the firmware's streaming
// modeling job with arm-like pose priors (2 mm / 0.3 deg per view), in 3 ms slices on one core.
// Prints per object: views, registered, points, median / p90 distance to the true surface,
// coverage of the true surface above the desk within 5 mm, median normal error, the job's
// thread CPU and wall time (and after the last frame), arena high-water, worst slice lateness.
//
// Options: --only NAME (substring), --views N (one view count instead of 134 and 60),
//          --seed S, --no-segment, --prior-mm MM --prior-deg DEG (prior noise, 1 sigma),
//          --known (take the priors as the poses: no refinement), --wall (slices, stage times and
//          lateness by the wall clock instead of the thread's CPU clock),
//          --diagnose (where coverage is lost: by height, normal, kept views and all views that
//          see it, best viewing angle; where the surface no kept view sees lies),
//          --elevations A,B,C (the three rings' elevations, degrees; default the capture plan's).
// Environment: BENCH_* override the firmware's modeling configuration (tune_from_env);
// BENCH_PLAIN_ROW=1 adds the untextured built-in box as a table row (its model judged like the
// others' when it is not refused);
// BENCH_DUMP=FILE writes each model point (x y height-above-desk nx ny nz distance-to-truth r g b,
// outside (1) or inside (-1) the true surface, normal error in degrees, the true normal).
#include <opencv2/core.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/bench/rendered_model.hpp"

using namespace magpie;

namespace {

// Experiments on the firmware's configuration without rebuilding (unset: as the firmware runs).
void tune_from_env(model::ModelConfig& c) {
  if (const char* e = std::getenv("BENCH_KLT_WINDOW")) c.tracker.klt_window = std::atoi(e);
  if (const char* e = std::getenv("BENCH_KLT_ITERATIONS")) c.tracker.klt_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_KLT_LEVELS")) c.tracker.klt_levels = std::atoi(e);
  if (const char* e = std::getenv("BENCH_KLT_BACK_LEVELS")) c.tracker.klt_back_levels = std::atoi(e);
  if (const char* e = std::getenv("BENCH_KLT_BACK_ITERATIONS")) c.tracker.klt_back_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_FB_MAX_PX")) c.tracker.fb_max_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_EPIPOLAR_UNIT_ITERATIONS")) c.tracker.epipolar_unit_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EPIPOLAR_ITERATIONS")) c.tracker.epipolar_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_NONKEY_BIRTH_LOST")) c.tracker.nonkey_birth_lost = std::atof(e);
  if (const char* e = std::getenv("BENCH_FEATURES")) c.tracker.max_features = std::atoi(e);
  if (const char* e = std::getenv("BENCH_QUALITY")) c.tracker.quality = std::atof(e);
  if (const char* e = std::getenv("BENCH_ROI_M")) c.birth_roi_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_ROI_QUALITY")) c.tracker.roi_quality = std::atof(e);
  if (const char* e = std::getenv("BENCH_MIN_DISTANCE")) c.tracker.min_distance = std::atof(e);
  if (const char* e = std::getenv("BENCH_SUBPIX_ITERATIONS")) c.tracker.subpix_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_SUBPIX_EPS")) c.tracker.subpix_eps = std::atof(e);
  if (const char* e = std::getenv("BENCH_MATCH_WINDOW")) c.match_window = std::atoi(e);
  if (const char* e = std::getenv("BENCH_LOOP_PER_FRAME")) c.loop_per_frame = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MATCH_RANSAC_METHOD")) c.match.ransac_method = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MATCH_RANSAC_UNIT_ITERATIONS")) c.match.ransac_unit_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MATCH_RANSAC_ITERATIONS")) c.match.ransac_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MATCH_RANSAC_SAMPLE")) c.match.ransac_sample = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MATCH_MIN_PUTATIVE")) c.match.min_putative = std::atoi(e);
  if (const char* e = std::getenv("BENCH_SLICE_GUARD")) c.slice_guard = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_KEYFRAME_EVERY")) c.keyframe_every = std::atoi(e);
  if (const char* e = std::getenv("BENCH_KEYFRAMES_ONLY")) c.keyframes_only = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_PRIOR_CENTRE_SIGMA_M")) c.sfm.prior_centre_sigma_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_PRIOR_ROT_SIGMA_DEG")) c.sfm.prior_rot_sigma_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_HUBER_PX")) c.sfm.huber_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_BA_TOL")) c.sfm.ba_rel_tolerance = std::atof(e);
  if (const char* e = std::getenv("BENCH_FINAL_BA_ITERATIONS")) c.sfm.final_ba_iterations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MAX_POINTS")) c.max_points = static_cast<std::size_t>(std::atol(e));
  if (const char* e = std::getenv("BENCH_PROJECT_CORNERS")) c.dense_project_corners = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_STRIDE")) c.dense.stride = std::atoi(e);
  if (const char* e = std::getenv("BENCH_FALLBACK_RADIUS")) c.refine.fallback_radius = std::atof(e);
  if (const char* e = std::getenv("BENCH_MIN_TEXTURE")) c.dense.min_texture = std::atof(e);
  if (const char* e = std::getenv("BENCH_MIN_NCC")) c.dense.min_ncc = std::atof(e);
  if (const char* e = std::getenv("BENCH_NOISE_GREY")) c.dense.noise_grey = std::atof(e);
  if (const char* e = std::getenv("BENCH_MIN_NCC_FLOOR")) c.dense.min_ncc_floor = std::atof(e);
  if (const char* e = std::getenv("BENCH_HALF_WINDOW")) c.dense.half_window = std::atoi(e);
  if (const char* e = std::getenv("BENCH_MAX_EDGE_PX")) c.dense.max_edge_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_MAX_EDGE_M")) c.dense.max_edge_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_FLAT_EDGE_PX")) c.dense.flat_edge_px = std::atof(e);
  if (const char* e = std::getenv("BENCH_FLAT_EDGE_M")) c.dense.flat_edge_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_FLAT_TOL_M")) c.dense.flat_tol_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_VOUCH_SHARE")) c.dense.vouch_share = std::atof(e);
  if (const char* e = std::getenv("BENCH_VOUCH_MIN")) c.dense.vouch_min = std::atoi(e);
  if (const char* e = std::getenv("BENCH_VOUCH_EVERY")) c.dense.vouch_every = std::atoi(e);
  if (const char* e = std::getenv("BENCH_CURVE_VOUCHED")) c.dense.curve_vouched = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_CURVE_MAX_DEG")) c.dense.curve_max_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_CURVE_MIN_TRIS")) c.dense.curve_min_tris = std::atoi(e);
  if (const char* e = std::getenv("BENCH_CURVE_MAX_RISE")) c.dense.curve_max_rise = std::atof(e);
  if (const char* e = std::getenv("BENCH_CURVE_NORMALS")) c.dense.curve_normals = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_CURVE_TEST")) c.dense.curve_test = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_NORMALS")) c.normals.enabled = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_NORMALS_CELL_M")) c.normals.cell_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_NORMALS_MIN_POINTS")) c.normals.min_points = std::atoi(e);
  if (const char* e = std::getenv("BENCH_NORMALS_MAX_FLATNESS")) c.normals.max_flatness = std::atof(e);
  if (const char* e = std::getenv("BENCH_NORMALS_MAX_TURN_DEG")) c.normals.max_turn_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_DENSE_PARTNERS")) c.dense_partners = std::atoi(e);
  if (const char* e = std::getenv("BENCH_VIS")) c.visibility.enabled = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_VIS_CELL_PX")) c.visibility.cell_px = std::atoi(e);
  if (const char* e = std::getenv("BENCH_VIS_SPLAT_M")) c.visibility.splat_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_VIS_MAX_VIEW_DEG")) c.visibility.max_view_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_VIS_HIDDEN_M")) c.visibility.hidden_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_VIS_MAX_POINT_VIEWS")) c.visibility.max_point_views = std::atol(e);
  if (const char* e = std::getenv("BENCH_VIS_TOL_M")) c.visibility.tol_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_VIS_MIN_SPLATS")) c.visibility.min_splats = std::atoi(e);
  if (const char* e = std::getenv("BENCH_VIS_MIN_BAD")) c.visibility.min_bad = std::atoi(e);
  if (const char* e = std::getenv("BENCH_VIS_BAD_SHARE")) c.visibility.bad_share = std::atof(e);
  if (const char* e = std::getenv("BENCH_DENSE_MIN_DEG")) c.dense_min_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_DENSE_MAX_DEG")) c.dense_max_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_REFINE_RADIUS")) c.refine.radius = std::atof(e);
  if (const char* e = std::getenv("BENCH_REFINE_PLANE_DIST")) c.refine.max_plane_dist = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND")) c.expand.enabled = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_STEP_M")) c.expand.step_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_CELL_M")) c.expand.cell_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_DIRECTIONS")) c.expand.directions = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MIN_TEXTURE")) c.expand.min_texture = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MIN_NCC")) c.expand.min_ncc = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MIN_VIEWS")) c.expand.min_views = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MAX_VIEWS")) c.expand.max_views = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MAX_VIEW_DEG")) c.expand.max_view_deg = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_DEPTH_STEPS")) c.expand.depth_steps = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_DEPTH_STEP_M")) c.expand.depth_step_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_PLAIN_MEAN_TOL")) c.expand.plain_mean_tol = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_PLAIN_MAX_STD")) c.expand.plain_max_std = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_PLAIN_GENERATIONS")) c.expand.plain_generations = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MAX_REACH")) c.expand.max_reach = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_SEED_MIN_CELLS")) c.expand.seed_min_cells = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_DEPTH_EDGE")) c.expand.reject_depth_edge = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_DESK_LIKE_M")) c.expand.desk_like_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_REFINE")) c.expand.refine_after = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_MAX_PLANE_GAP_M")) c.expand.max_plane_gap_m = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_DETREND")) c.expand.detrend = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_VERIFY_SEEDS")) c.expand.verify_seeds = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_VERIFY_MAX_SHIFT")) c.expand.verify_max_shift = std::atoi(e);
  if (const char* e = std::getenv("BENCH_EXPAND_SEED_PLAIN_SHARE")) c.expand.seed_plain_share = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_WEAK_SEEDS")) c.expand.weak_seeds = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_EXPAND_DROP_UNVERIFIED")) c.expand.drop_unverified = std::atoi(e) != 0;
  if (const char* e = std::getenv("BENCH_MIN_TEXTURE_SHARE")) c.min_texture_share = std::atof(e);
  if (const char* e = std::getenv("BENCH_MIN_OBJECT_POINTS")) c.min_object_points = std::atol(e);
  if (const char* e = std::getenv("BENCH_TEXTURE_GRADIENT")) c.texture.min_gradient = std::atof(e);
  if (const char* e = std::getenv("BENCH_EXPAND_MAX_NEW")) c.expand.max_new = static_cast<std::size_t>(std::atol(e));
}

const char* mark(bool met) { return met ? "met" : "MISSED"; }

struct Totals {
  int rows = 0, missed = 0;
};

void print_row(const std::string& name, const rendered::RunResult& r, const rendered::Scores& s, Totals& tot) {
  const bool acc = s.median_mm <= 1.0 && s.p90_mm <= 3.0;
  const bool cov = s.coverage_pct >= 80.0;
  const bool nrm = s.normal_median_deg <= 15.0;
  const bool spd = r.views < 134 || r.cpu_s <= 5.0;
  const bool mem = r.high_water_mib <= 64.0;
  const bool lat = r.after_last_cpu_s <= 1.0;
  ++tot.rows;
  tot.missed += !(acc && cov && nrm && spd && mem && lat);
  std::printf("%-22s %4d %4d %7ld  %5.2f/%5.2f %-6s %5.1f %-6s %5.1f %-6s %5.2f/%5.2f %-6s %5.2f/%5.2f %-6s %5.1f %-6s %6.1f\n",
              name.c_str(), r.views, r.registered, r.points, s.median_mm, s.p90_mm, mark(acc), s.coverage_pct, mark(cov),
              s.normal_median_deg, mark(nrm), r.cpu_s, r.wall_s, mark(spd), r.after_last_cpu_s, r.after_last_wall_s,
              mark(lat), r.high_water_mib, mark(mem), r.worst_late_ms);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // the one-core figure
  cv::setRNGSeed(1);
  std::string only;
  std::vector<int> view_counts{134, 60};
  std::uint64_t seed = 1;
  bool segment = true, known = false, wall = false, diagnose = false;
  double prior_mm = 2.0, prior_deg = 0.3;
  std::array<double, 3> elevations = capture::CaptureParams{}.elevations_deg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--only" && i + 1 < argc) only = argv[++i];
    else if (a == "--views" && i + 1 < argc) view_counts = {std::atoi(argv[++i])};
    else if (a == "--seed" && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--no-segment") segment = false;
    else if (a == "--known") known = true;
    else if (a == "--wall") wall = true;
    else if (a == "--diagnose") diagnose = true;
    else if (a == "--prior-mm" && i + 1 < argc) prior_mm = std::atof(argv[++i]);
    else if (a == "--prior-deg" && i + 1 < argc) prior_deg = std::atof(argv[++i]);
    else if (a == "--elevations" && i + 1 < argc &&
             std::sscanf(argv[++i], "%lf,%lf,%lf", &elevations[0], &elevations[1], &elevations[2]) == 3) {
    } else {
      std::fprintf(stderr, "usage: bench_model_rendered [--only NAME] [--views N] [--seed S] [--no-segment] [--prior-mm MM] [--prior-deg DEG] [--known] [--wall] [--diagnose] [--elevations A,B,C]\n");
      return 2;
    }
  }

  std::vector<std::string> objects = rendered::bench_objects();
  if (std::getenv("BENCH_PLAIN_ROW")) objects.push_back("builtin:plain");

  std::printf("Targets: median <= 1 mm and p90 <= 3 mm to the true surface; coverage >= 80%% within 5 mm; median normal\n"
              "error <= 15 deg; 134 frames in <= 5 s thread CPU (one core); <= 1 s after the last frame; arena <= 64 MiB.\n"
              "Priors: true pose + N(0, 2 mm) per axis, N(0, 0.3 deg) about camera x and y; 3 ms slices by the %s clock; seed %llu.\n"
              "Rings at %g/%g/%g deg elevation, 0.3 m.\n\n",
              wall ? "wall" : "thread-CPU", static_cast<unsigned long long>(seed), elevations[0], elevations[1], elevations[2]);
  std::printf("%-22s %4s %4s %7s  %-18s %-12s %-12s %-23s %-23s %-12s %6s\n", "object", "view", "reg", "points",
              "med/p90 mm", "cover %", "normal deg", "cpu/wall s", "after last cpu/wall s", "arena MiB", "late ms");
  Totals tot;
  for (const std::string& obj : objects) {
    const std::string name = obj.rfind("builtin:", 0) == 0 ? obj : std::filesystem::path(obj).filename().string();
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    auto scene = rendered::load_scene(obj, seed);
    if (!scene) {
      std::printf("%-22s error:%d %s\n", name.c_str(), static_cast<int>(scene.error().code), scene.error().text);
      ++tot.missed;
      continue;
    }
    const rendered::SurfaceTruth truth((*scene)->meshes[0], (*scene)->object_pose);
    const std::vector<pc::OrientedPoint> samples = diagnose ? rendered::coverage_samples(**scene) : std::vector<pc::OrientedPoint>{};
    for (int views : view_counts) {
      rendered::RunSpec spec;
      spec.capture.views = views;
      spec.capture.seed = seed;
      spec.capture.prior_mm = prior_mm;
      spec.capture.prior_deg = prior_deg;
      spec.capture.elevations_deg = elevations;
      spec.segment = segment;
      spec.cpu_clock = !wall;
      spec.tune = tune_from_env;
      if (const char* e = std::getenv("BENCH_KEEP_FRAMES")) spec.keep_frames = std::atoi(e);
      if (known) spec.poses = model::PoseMode::known;
      if (diagnose) spec.visibility = &samples;
      const rendered::RunResult r = rendered::run_capture(**scene, spec);
      const model::ModelSummary& m = r.summary;
      if (!r.status) {
        std::printf("%-22s %4d error:%d %s\n", name.c_str(), views, static_cast<int>(r.status.code()), r.status.error().text);
        ++tot.missed;
      } else {
        print_row(name, r, rendered::score(**scene, truth, r.model), tot);
        if (diagnose) {
          rendered::print_coverage_diagnosis(stderr, **scene, samples, r.visibility, r.model);
          rendered::print_feature_diagnosis(stderr, **scene, samples, r.feature_truth, r.model);
        }
        std::fprintf(stderr, "  [%s/%d] kept frames' poses: median centre %.2f mm, rotation %.3f deg (priors %.2f mm, %.3f deg)\n",
                     name.c_str(), views, r.pose_mm, r.pose_deg, r.prior_pose_mm, r.prior_pose_deg);
        if (const char* dump = std::getenv("BENCH_DUMP")) {
          if (std::FILE* df = std::fopen(dump, "w")) {
            for (const auto& p : r.model) {
              Vec3 tn, q;
              const Vec3 x(p.x, p.y, p.z), m(p.nx, p.ny, p.nz);
              const double d = truth.distance(x, &tn, &q);
              // Outside the true surface (+1) or inside it (-1), by the nearest face's normal;
              // the normal's error in degrees (-1 without one).
              const int side = tn.dot(x - q) >= 0 ? 1 : -1;
              const double err = tn.squaredNorm() > 0 && m.squaredNorm() > 0
                                     ? rad2deg(std::acos(std::clamp(tn.dot(m.normalized()), -1.0, 1.0))) : -1.0;
              std::fprintf(df, "%g %g %g %g %g %g %g %d %d %d %d %.1f %.4f %.4f %.4f\n", p.x, p.y, p.z - (*scene)->table_z, p.nx, p.ny,
                           p.nz, d, p.r, p.g, p.b, side, err, tn.x(), tn.y(), tn.z());
            }
            std::fclose(df);
          }
        }
        long low = 0, far = 0;
        long zh[8] = {};
        for (const auto& p : r.model) {
          low += p.z < (*scene)->table_z + 0.003;
          const bool f = truth.distance(Vec3(p.x, p.y, p.z)) > 0.01;
          far += f;
          if (f) ++zh[std::clamp(static_cast<int>((p.z - (*scene)->table_z) / 0.02), 0, 7)];
        }
        std::fprintf(stderr, "  far points by height above the desk (2 cm bands):");
        for (long c : zh) std::fprintf(stderr, " %ld", c);
        std::fprintf(stderr, "\n");
        std::fprintf(stderr, "  [%s/%d] points on the desk %ld, over 10 mm off the surface %ld\n", name.c_str(), views, low, far);
      }
      std::fprintf(stderr, wall ? "  [%s/%d] stages wall s:" : "  [%s/%d] stages cpu s:", name.c_str(), views);
      for (int k = 0; k < model::kStages - 2; ++k)
        std::fprintf(stderr, " %s %.2f", model::stage_name(static_cast<model::Stage>(k)), m.stage_us[k] * 1e-6);
      std::fprintf(stderr, " | late %.1f ms in %s, %ld of %ld slices over %.2f ms late (%ld during the capture), %ld units deferred | dense pairs %d tri %d used %d px %ld acc %ld rej tex %ld ncc %ld edge %ld plane %ld | seg %s (inliers %ld, normal z %.3f) kept %ld removed %ld (floating parts %d of %d, %ld points)\n",
                   r.worst_late_ms, model::stage_name(r.worst_late_stage), r.late_slices, r.slices,
                   static_cast<double>(rendered::RunSpec{}.late_slack_us) * 1e-3, r.late_capture_slices, r.deferred_units, m.dense_pairs, m.dense.triangles, m.dense.triangles_used, m.dense.pixels, m.dense.accepted,
                   m.dense.rej_texture, m.dense.rej_ncc, m.dense.rej_edge, m.dense.rej_plane,
                   m.segment.plane_found ? "plane" : "no-plane", m.segment.plane_inliers, m.segment.normal.z(), m.segment.kept, m.segment.removed,
                   m.segment.parts.parts - m.segment.parts.kept_parts, m.segment.parts.parts, m.segment.parts.removed);
      std::fprintf(stderr, "  [%s/%d] object's surface textured %.1f %% (%ld of %ld points looked at)\n", name.c_str(), views,
                   100 * m.texture.share(), m.texture.textured, m.texture.samples);
      std::fprintf(stderr, "  triangles with a projected corner %d, their points %ld; long flat triangles %d; plain pixels vouched %ld (%ld on curved patches)\n",
                   m.dense.projected_used, m.dense.projected_accepted, m.dense.flat_used, m.dense.vouched, m.dense.vouched_curved);
      std::fprintf(stderr, "  refine: %ld points, %ld refit (%ld wide), %ld isolated, %ld off surface, %ld in weak layers (%ld of %ld cells)\n", m.refine.points, m.refine.refit, m.refine.refit_wide, m.refine.isolated, m.refine.off_surface, m.refine.layered, m.refine.layers.cells_marked, m.refine.layers.cells);
      std::fprintf(stderr, "  expand: %.3f s, %s%ld seeds, %ld candidates (%ld tried), added %ld textured %ld plain; rejected desk-like %ld views %ld ncc %ld plain %ld floor %ld depth edge %ld plane gap %ld reach %ld, weak seeds %ld, unverified seeds %ld (%ld dropped)\n",
                   m.expand.us * 1e-6, m.expand.skipped ? "skipped, " : "", m.expand.seeds, m.expand.candidates, m.expand.tried, m.expand.textured,
                   m.expand.plain, m.expand.rej_desk, m.expand.rej_views, m.expand.rej_ncc, m.expand.rej_plain, m.expand.rej_floor, m.expand.rej_edge, m.expand.rej_gap, m.expand.rej_reach, m.expand.weak_seeds, m.expand.unverified_seeds, m.expand.dropped);
      if (m.visibility.points > 0)
        std::fprintf(stderr, "  visibility: %.3f s, %ld points, %ld views, %ld tests, dropped %ld (%ld mostly behind)\n",
                     m.visibility.us * 1e-6, m.visibility.points, m.visibility.views, m.visibility.tests,
                     m.visibility.dropped, m.visibility.dropped_behind);
      if (m.normals.points > 0)
        std::fprintf(stderr, "  normal pass: %ld points, %ld cells (%ld fitted%s), %ld normals changed, %ld turned too far\n",
                     m.normals.points, m.normals.cells, m.normals.fitted_cells, m.normals.skipped ? ", table full" : "",
                     m.normals.changed, m.normals.turned_away);
      if (m.expand.textured + m.expand.plain > 0)
        std::fprintf(stderr, "  refine after expansion: %ld points, %ld isolated, %ld off surface, %ld in weak layers\n",
                     m.refine_after_expand.points, m.refine_after_expand.isolated, m.refine_after_expand.off_surface,
                     m.refine_after_expand.layered);
      std::fprintf(stderr, "  [%s/%d] features %ld (median %d) tracks %d sparse %d rms %.2f px, arena %.1f MiB; pairs matched %d (%d matches)\n",
                   name.c_str(), views, m.features, m.median_features, m.tracks, m.sparse_points, m.rms_px, r.high_water_mib,
                   m.pairs_matched + m.loop_pairs, m.matches);
    }
  }
  // The untextured object must be refused with the texture error, not modeled: at 24 views and
  // at every view count of the table (--views N: at N only).
  if (only.empty() || std::string("builtin:plain").find(only) != std::string::npos) {
    auto plain = rendered::load_scene("builtin:plain", seed);
    std::vector<int> plain_views = view_counts;
    if (view_counts.size() > 1) plain_views.insert(plain_views.begin(), 24);
    for (int views : plain_views) {
      rendered::RunSpec spec;
      spec.capture.views = views;
      spec.capture.seed = seed;
      spec.tune = tune_from_env;
      const rendered::RunResult r = plain ? rendered::run_capture(**plain, spec) : rendered::RunResult{};
      const bool refused = plain && !r.status && r.status.code() == Err::no_texture;
      std::printf("%-22s %4d refused with no_texture: %s (%s)\n", "builtin:plain", views, mark(refused),
                  plain ? (r.status ? "modeled" : r.status.error().text) : plain.error().text);
      tot.missed += !refused;
    }
  }
  std::printf("\n%d rows, %d with a target MISSED\n", tot.rows, tot.missed);
  return 0;
}
