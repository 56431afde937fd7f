// magpie model --images DIR --par FILE [--poses none|prior|known] [--object X,Y,Z]
//              [--ordered] [--no-dense] [--stride N] --out DIR
// Builds a model from a folder of images with the Middlebury par file naming them (and giving
// K; with --poses prior|known also R, t). Writes DIR/model.ply, DIR/poses_par.txt,
// DIR/model.json. --ordered: the images are a stream (KLT between consecutive frames); default
// is an unordered set. --object X,Y,Z keeps dense points within --radius (default 0.15 m) of
// that world point (desk-plane segmentation, algo/model/desk_segment.hpp; a radius crop if no plane is found).
// Progress bar on stderr when it is a terminal. Bad input / failure: "error:<code> <text>" on
// stderr, exit 2.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "algo/model/model_job.hpp"
#include "algo/model/model_output.hpp"
#include "algo/model/par_file.hpp"
#include "firmware/cli.hpp"

namespace magpie::cli {
namespace {

int fail(const Error& e) {
  std::fprintf(stderr, "error:%d %s\n", static_cast<int>(e.code), e.text);
  return 2;
}

std::uint64_t wall_us(const void*) {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

void draw_bar(double f, const char* stage) {
  int w = 40, n = static_cast<int>(f * w + 0.5);
  std::fprintf(stderr, "\r[%.*s%*s] %3d%% %-8s", n, "########################################", w - n, "",
               static_cast<int>(f * 100 + 0.5), stage);
  std::fflush(stderr);
}

}  // namespace

int model_main(int argc, char** argv) {
  std::string images, par, out, poses = "none";
  bool ordered = false, dense = true, have_object = false;
  double object[3] = {0, 0, 0}, radius = 0.15;
  int stride = 0;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto need = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)flag;
      return argv[++i];
    };
    const char* v = nullptr;
    if (a == "--images" && (v = need("--images"))) images = v;
    else if (a == "--par" && (v = need("--par"))) par = v;
    else if (a == "--out" && (v = need("--out"))) out = v;
    else if (a == "--poses" && (v = need("--poses"))) poses = v;
    else if (a == "--stride" && (v = need("--stride"))) stride = std::atoi(v);
    else if (a == "--radius" && (v = need("--radius"))) radius = std::atof(v);
    else if (a == "--object" && (v = need("--object"))) {
      if (std::sscanf(v, "%lf,%lf,%lf", &object[0], &object[1], &object[2]) != 3)
        return fail(Error::make(Err::bad_argument, "--object wants X,Y,Z, got '%s'", v));
      have_object = true;
    } else if (a == "--ordered") ordered = true;
    else if (a == "--no-dense") dense = false;
    else if (a == "--help" || a == "-h") {
      std::printf("magpie model --images DIR --par FILE [--poses none|prior|known] [--object X,Y,Z [--radius R]]\n"
                  "             [--ordered] [--no-dense] [--stride N] --out DIR\n");
      return 0;
    } else {
      return fail(Error::make(Err::bad_argument, "unknown or incomplete option '%s' (see --help)", a.c_str()));
    }
  }
  if (images.empty() || par.empty() || out.empty())
    return fail(Error::make(Err::bad_argument, "--images, --par and --out are required"));
  model::PoseMode mode;
  if (poses == "none") mode = model::PoseMode::none;
  else if (poses == "prior") mode = model::PoseMode::prior;
  else if (poses == "known") mode = model::PoseMode::known;
  else return fail(Error::make(Err::bad_argument, "--poses none|prior|known, got '%s'", poses.c_str()));

  auto views = model::read_par(par);
  if (!views) return fail(views.error());
  std::vector<std::string> names;
  for (const auto& v : *views) names.push_back(v.name);
  model::FolderSource src(images, names);
  model::ModelConfig cfg;
  const Mat3& K = (*views)[0].K;
  cfg.K = model::Intrinsics{K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  cfg.poses = mode;
  cfg.tracker.sequential = ordered;
  cfg.dense_enabled = dense;
  if (stride > 0) cfg.dense.stride = stride;
  if (have_object) {
    cfg.crop = true;
    cfg.crop_centre = Vec3(object[0], object[1], object[2]);
    cfg.crop_radius = radius;
  }
  for (const auto& v : *views) {
    cfg.given_R.push_back(v.R);
    cfg.given_t.push_back(v.t);
  }
  std::vector<std::uint8_t> buf(64u << 20);  // the emulator board's modeling arena size
  Arena arena("modeling", buf.data(), buf.size());
  model::ModelJob job(src, arena, cfg);
  const bool tty = isatty(STDERR_FILENO) != 0;
  StepState st = StepState::running;
  while (st == StepState::running) {
    Budget b{wall_us, nullptr, wall_us(nullptr) + 100000};  // 0.1 s slices between bar redraws
    st = job.step(b);
    if (tty) draw_bar(job.progress(), model::stage_name(job.stage()));
  }
  if (tty) std::fprintf(stderr, "\n");
  if (st == StepState::failed) return fail(job.error());
  Status s = model::write_model_outputs(out, job, names, cfg.K);
  if (!s) return fail(s.error());
  const auto& sum = job.summary();
  double total = 0;
  for (double us : sum.stage_us) total += us * 1e-6;
  std::printf("ok registered %d/%d views, %d sparse points, rms %.3f px, %ld dense points, %.2f s, arena %.1f MiB -> %s\n",
              sum.registered, sum.frames, sum.sparse_points, sum.rms_px, sum.dense_points, total,
              static_cast<double>(sum.arena_high_water) / (1 << 20), out.c_str());
  return 0;
}

}  // namespace magpie::cli
