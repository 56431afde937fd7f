#include "algo/model/model_output.hpp"

#include <cstdio>
#include <filesystem>

#include "algo/model/par_file.hpp"
#include "algo/pointcloud/ply_io.hpp"

namespace magpie::model {

std::string summary_json(const ModelJob& job, const std::vector<std::string>& names) {
  const ModelSummary& s = job.summary();
  std::string j = "{\n";
  char buf[256];
  auto kv = [&](const char* k, double v, bool last = false) {
    std::snprintf(buf, sizeof buf, "  \"%s\": %.6g%s\n", k, v, last ? "" : ",");
    j += buf;
  };
  kv("frames", s.frames);
  kv("registered_views", s.registered);
  kv("features_total", static_cast<double>(s.features));
  kv("median_features_per_frame", s.median_features);
  kv("pairs_matched", s.pairs_matched);
  kv("loop_pairs", s.loop_pairs);
  kv("matches", s.matches);
  kv("tracks", s.tracks);
  kv("sparse_points", s.sparse_points);
  kv("reprojection_rms_px", s.rms_px);
  kv("dense_pairs", s.dense_pairs);
  kv("dense_points", static_cast<double>(s.dense_points));
  kv("dense_rejected_texture", static_cast<double>(s.dense.rej_texture));
  kv("dense_rejected_ncc", static_cast<double>(s.dense.rej_ncc));
  kv("dense_rejected_plane", static_cast<double>(s.dense.rej_plane));
  kv("dense_vouched", static_cast<double>(s.dense.vouched));
  kv("arena_high_water_bytes", static_cast<double>(s.arena_high_water));
  kv("arena_capacity_bytes", static_cast<double>(s.arena_capacity));
  j += "  \"stage_seconds\": {";
  double total = 0;
  for (int i = 0; i < kStages - 2; ++i) {
    std::snprintf(buf, sizeof buf, "%s\"%s\": %.4f", i ? ", " : "", stage_name(static_cast<Stage>(i)), s.stage_us[i] * 1e-6);
    j += buf;
    total += s.stage_us[i] * 1e-6;
  }
  std::snprintf(buf, sizeof buf, ", \"total\": %.4f},\n", total);
  j += buf;
  j += "  \"registered\": [";
  bool first = true;
  for (int f = 0; f < job.frames(); ++f)
    if (job.registered(f)) {
      j += first ? "\"" : ", \"";
      j += f < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(f)] : std::to_string(f);
      j += "\"";
      first = false;
    }
  j += "]\n}\n";
  return j;
}

Status write_model_outputs(const std::string& dir, const ModelJob& job, const std::vector<std::string>& names,
                           const Intrinsics& K) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error::make(Err::io, "cannot create '%s': %s", dir.c_str(), ec.message().c_str());
  auto pts = job.points();
  MAGPIE_TRY(pc::write_ply(dir + "/model.ply", pts, pc::PlyFormat::binary_little_endian, true));
  std::vector<ViewPose> views;
  for (int f = 0; f < job.frames(); ++f) {
    if (!job.registered(f)) continue;
    ViewPose v;
    v.name = f < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(f)] : std::to_string(f);
    v.K << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1;
    v.R = job.camera(f).R;
    v.t = job.camera(f).t;
    views.push_back(v);
  }
  MAGPIE_TRY(write_par(dir + "/poses_par.txt", views));
  std::FILE* f = std::fopen((dir + "/model.json").c_str(), "w");
  if (!f) return Error::make(Err::io, "cannot write '%s/model.json'", dir.c_str());
  std::string j = summary_json(job, names);
  std::fwrite(j.data(), 1, j.size(), f);
  if (std::fclose(f) != 0) return Error::make(Err::io, "write to '%s/model.json' failed", dir.c_str());
  return ok_status();
}

}  // namespace magpie::model
