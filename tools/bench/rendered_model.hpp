// Modeling judged against the TRUE mesh: an object on the emulator's desk is rendered from
// rings of wrist-camera views, the firmware's modeling job is fed those frames with arm-like
// pose priors (true pose perturbed per view), and the model is scored from the object's own
// mesh — distance of each model point to the true surface, coverage of the true surface above
// the desk, normal error against the nearest true face. Shared by bench_model_rendered and
// tests/model/test_model_rendered.cpp (header-only: both link the same libraries and neither
// owns a library of its own).
#pragma once
#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "algo/capture/capture_plan.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mesh.hpp"
#include "algo/mesh/surface_sampling.hpp"
#include "algo/model/model_job.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/renderer.hpp"
#include "boards/emulator/renderer_environment.hpp"
#include "firmware/model_job.hpp"

namespace magpie::rendered {

// ---- capture ------------------------------------------------------------------------------

struct CaptureSpec {
  int views = 134;
  double radius = 0.30;                         // camera to object centre [m]
  // The capture plan's rings (the mission's and this bench's elevations are the same).
  std::array<double, 3> elevations_deg = capture::CaptureParams{}.elevations_deg;
  double prior_mm = 2.0;                        // per-view pose prior noise (1 sigma): position
  double prior_deg = 0.3;                       // and orientation, about x and y of the camera
  std::uint64_t seed = 1;                       // render noise and prior noise
};

// Full rings around the object (the base drives round it between rings), views spread over the
// rings in proportion to their circumference, walked as one serpentine stream so consecutive
// frames stay close for KLT (each ring starts where the previous one ended).
inline std::vector<Pose3> ring_capture(const Vec3& centre, const CaptureSpec& c) {
  const std::size_t R = c.elevations_deg.size();
  std::vector<double> w(R);
  double sum = 0;
  for (std::size_t r = 0; r < R; ++r) sum += w[r] = std::cos(deg2rad(c.elevations_deg[r]));
  std::vector<int> n(R);
  int given = 0;
  for (std::size_t r = 0; r < R; ++r) given += n[r] = static_cast<int>(std::floor(c.views * w[r] / sum));
  for (std::size_t r = 0; given < c.views; r = (r + 1) % R, ++given) ++n[r];
  std::vector<Pose3> poses;
  double az0 = 0;
  for (std::size_t r = 0; r < R; ++r) {
    const double el = deg2rad(c.elevations_deg[r]);
    const double dir = r % 2 == 0 ? 1.0 : -1.0;
    for (int k = 0; k < n[r]; ++k) {
      const double az = az0 + dir * 2 * kPi * k / n[r];
      const Vec3 eye = centre + c.radius * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      poses.push_back(capture::look_at(eye, centre));
    }
    az0 += dir * 2 * kPi * (n[r] - 1) / n[r];
  }
  return poses;
}

struct Prior {
  Mat3 R;  // x_cam = R x_world + t
  Vec3 t;
};

// What the arm's joint encoders and the base odometry would give: the true camera pose off by
// a small independent error per view.
inline std::vector<Prior> perturbed_priors(const std::vector<Pose3>& camera_world, const CaptureSpec& c) {
  std::mt19937_64 rng(c.seed * 7919 + 17);
  std::normal_distribution<double> mm(0, c.prior_mm * 1e-3), rad(0, deg2rad(c.prior_deg));
  std::vector<Prior> out;
  for (const Pose3& cw : camera_world) {
    const double ax = rad(rng), ay = rad(rng);
    const Vec3 dt(mm(rng), mm(rng), mm(rng));
    const Mat3 R = (Eigen::AngleAxisd(ax, Vec3::UnitX()) * Eigen::AngleAxisd(ay, Vec3::UnitY())).toRotationMatrix() *
                   cw.linear().transpose();
    const Vec3 t = -cw.linear().transpose() * cw.translation() + dt;
    out.push_back({R, t});
  }
  return out;
}

// ---- truth --------------------------------------------------------------------------------

// Closest point on a triangle (Ericson, Real-Time Collision Detection 5.1.5).
inline Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double den = 1 / (va + vb + vc);
  return a + ab * (vb * den) + ac * (vc * den);
}

// The object's true surface in the world frame, with a uniform grid of its faces so the nearest
// face of a point is found by searching shells of cells outwards.
class SurfaceTruth {
 public:
  static constexpr double kCell = 0.004;  // [m]
  static constexpr double kMax = 0.05;    // distances beyond are reported as this (far outliers)

  SurfaceTruth(const mesh::Mesh& m, const Pose3& pose) {
    for (const auto& v : m.vertices) v_.push_back(pose * v.cast<double>());
    for (std::size_t f = 0; f < m.faces.size(); ++f) {
      const auto& F = m.faces[f];
      const Vec3 &a = v_[static_cast<std::size_t>(F[0])], &b = v_[static_cast<std::size_t>(F[1])],
                 &c = v_[static_cast<std::size_t>(F[2])];
      const Vec3 n = (b - a).cross(c - a);
      if (n.norm() < 1e-18) continue;
      faces_.push_back(F);
      normals_.push_back(n.normalized());
    }
    lo_ = Vec3::Constant(1e9);
    Vec3 hi = Vec3::Constant(-1e9);
    for (const auto& v : v_) lo_ = lo_.cwiseMin(v), hi = hi.cwiseMax(v);
    for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, static_cast<int>(std::ceil((hi[k] - lo_[k]) / kCell)));
    cells_.assign(static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2], {});
    for (std::size_t f = 0; f < faces_.size(); ++f) {
      Vec3 flo = Vec3::Constant(1e9), fhi = Vec3::Constant(-1e9);
      for (int k = 0; k < 3; ++k) flo = flo.cwiseMin(vert(f, k)), fhi = fhi.cwiseMax(vert(f, k));
      const auto a = cell_of(flo), b = cell_of(fhi);
      for (int z = a[2]; z <= b[2]; ++z)
        for (int y = a[1]; y <= b[1]; ++y)
          for (int x = a[0]; x <= b[0]; ++x) cells_[index(x, y, z)].push_back(static_cast<int>(f));
    }
  }

  // Distance to the nearest face (capped at kMax) and that face's outward normal.
  double distance(const Vec3& p, Vec3* normal = nullptr, Vec3* closest = nullptr) const {
    const auto c = cell_of(p);
    double best = kMax;
    int best_f = -1;
    Vec3 best_q = p;
    const int rmax = static_cast<int>(std::ceil(kMax / kCell)) + 1;
    for (int r = 0; r <= rmax; ++r) {
      for (int z = c[2] - r; z <= c[2] + r; ++z)
        for (int y = c[1] - r; y <= c[1] + r; ++y)
          for (int x = c[0] - r; x <= c[0] + r; ++x) {
            if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;
            if (x < 0 || y < 0 || z < 0 || x >= dims_[0] || y >= dims_[1] || z >= dims_[2]) continue;
            for (int f : cells_[index(x, y, z)]) {
              const Vec3 q = closest_on_triangle(p, vert(f, 0), vert(f, 1), vert(f, 2));
              const double d = (p - q).norm();
              if (d < best) best = d, best_f = f, best_q = q;
            }
          }
      // Faces in cells further out are at least r cells away (also for points off the grid:
      // projecting onto the grid's box brings a point no nearer to the faces inside it).
      if (best <= r * kCell) break;
    }
    if (normal) *normal = best_f >= 0 ? normals_[static_cast<std::size_t>(best_f)] : Vec3::Zero();
    if (closest) *closest = best_q;
    return best;
  }

 private:
  const Vec3& vert(std::size_t f, int k) const { return v_[static_cast<std::size_t>(faces_[f][static_cast<std::size_t>(k)])]; }
  std::array<int, 3> cell_of(const Vec3& p) const {
    std::array<int, 3> c{};
    for (int k = 0; k < 3; ++k) c[static_cast<std::size_t>(k)] = std::clamp(static_cast<int>(std::floor((p[k] - lo_[k]) / kCell)), 0, dims_[k] - 1);
    return c;
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims_[1] + static_cast<std::size_t>(y)) * dims_[0] + static_cast<std::size_t>(x);
  }

  std::vector<Vec3> v_;
  std::vector<std::array<std::int32_t, 3>> faces_;
  std::vector<Vec3> normals_;
  Vec3 lo_;
  std::array<int, 3> dims_{};
  std::vector<std::vector<int>> cells_;
};

struct Scores {
  long points = 0;             // model points scored
  double median_mm = 0, p90_mm = 0;
  double coverage_pct = 0;     // true surface above the desk within 5 mm of a model point
  double normal_median_deg = 0;
  long truth_samples = 0;
};

// Hash grid of model points: "is any point within r of q" for the coverage figure.
class PointGrid {
 public:
  PointGrid(std::span<const pc::OrientedPoint> pts, double cell) : cell_(cell) {
    for (std::size_t i = 0; i < pts.size(); ++i) map_[key(Vec3(pts[i].x, pts[i].y, pts[i].z))].push_back(i);
    pts_ = pts;
  }
  bool any_within(const Vec3& q, double r) const {
    const auto k = cell3(q);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = map_.find(pack(k[0] + dx, k[1] + dy, k[2] + dz));
          if (it == map_.end()) continue;
          for (std::size_t i : it->second)
            if ((Vec3(pts_[i].x, pts_[i].y, pts_[i].z) - q).squaredNorm() <= r * r) return true;
        }
    return false;
  }

 private:
  std::array<long, 3> cell3(const Vec3& p) const {
    return {static_cast<long>(std::floor(p.x() / cell_)), static_cast<long>(std::floor(p.y() / cell_)),
            static_cast<long>(std::floor(p.z() / cell_))};
  }
  static std::uint64_t pack(long x, long y, long z) {
    return (static_cast<std::uint64_t>(x & 0x1fffff) << 42) | (static_cast<std::uint64_t>(y & 0x1fffff) << 21) |
           static_cast<std::uint64_t>(z & 0x1fffff);
  }
  std::uint64_t key(const Vec3& p) const {
    const auto c = cell3(p);
    return pack(c[0], c[1], c[2]);
  }
  double cell_;
  std::span<const pc::OrientedPoint> pts_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> map_;
};

inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// The true surface the coverage figure is judged on: area-weighted samples of the object's mesh
// above the desk top only (the face standing on the desk cannot be seen).
inline std::vector<pc::OrientedPoint> coverage_samples(const emu::StudioScene& S, std::size_t samples = 40000) {
  std::vector<pc::OrientedPoint> out;
  for (const auto& q : mesh::sample_surface(S.meshes[0], samples, 12345, S.object_pose))
    if (q.z >= S.table_z + 0.003) out.push_back(q);
  return out;
}

// Every model point is scored (a point left on the desk or in the background counts against
// the model). Coverage samples the true surface area-weighted (coverage_samples).
inline Scores score(const emu::StudioScene& S, const SurfaceTruth& truth, std::span<const pc::OrientedPoint> pts,
                    std::size_t samples = 40000) {
  Scores s;
  std::vector<double> d, ang;
  d.reserve(pts.size());
  ang.reserve(pts.size());
  for (const auto& p : pts) {
    Vec3 n;
    d.push_back(truth.distance(Vec3(p.x, p.y, p.z), &n));
    const Vec3 m(p.nx, p.ny, p.nz);
    if (n.squaredNorm() > 0 && m.squaredNorm() > 0) ang.push_back(rad2deg(std::acos(std::clamp(n.dot(m.normalized()), -1.0, 1.0))));
  }
  s.points = static_cast<long>(pts.size());
  s.median_mm = quantile(d, 0.5) * 1e3;
  s.p90_mm = quantile(d, 0.9) * 1e3;
  s.normal_median_deg = quantile(ang, 0.5);
  const PointGrid grid(pts, 0.005);
  long seen = 0, covered = 0;
  for (const auto& q : coverage_samples(S, samples)) {
    ++seen;
    covered += grid.any_within(Vec3(q.x, q.y, q.z), 0.005) ? 1 : 0;
  }
  s.truth_samples = seen;
  s.coverage_pct = seen ? 100.0 * static_cast<double>(covered) / static_cast<double>(seen) : 0;
  return s;
}

// ---- the run ------------------------------------------------------------------------------

inline double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
inline std::uint64_t thread_cpu_us(const void*) { return static_cast<std::uint64_t>(thread_cpu_s() * 1e6); }
inline std::uint64_t wall_us(const void*) {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

// How the capture saw one true-surface sample (from the renderer's z-buffer): views in which it
// is in the image, in front of the camera's ray and not hidden; of those, views whose pixels
// the frame store keeps for the dense stage; the smallest angle between its true normal and a
// kept view's ray (90 when no kept view sees it).
struct Visibility {
  int views = 0, kept = 0;
  float best_deg = 90;
};

struct RunResult {
  Status status = ok_status();
  int views = 0, registered = 0;
  long points = 0;
  double cpu_s = 0, wall_s = 0;                 // the job's own work, frames fed as they come
  double after_last_cpu_s = 0, after_last_wall_s = 0;  // from finish_capture() to done
  double worst_late_ms = 0;
  // Slices, and those that ended more than RunSpec::late_slack_us past their deadline (in all,
  // and while frames still came: the arm moving). With every control task due, the emulator
  // board's tick (5 ms at 200 Hz) holds the task table's budgets (1.55 ms) and the 3 ms slice
  // with 0.45 ms to spare; a slice later than that delays the next tick's control tasks.
  long slices = 0, late_slices = 0, late_capture_slices = 0;
  long deferred_units = 0;  // units the job's slice guard left for the next slice
  model::Stage worst_late_stage = model::Stage::track;
  double high_water_mib = 0, capacity_mib = 0;
  model::ModelSummary summary;
  std::vector<pc::OrientedPoint> model;
  std::vector<Visibility> visibility;  // per RunSpec::visibility sample (diagnostic)
  // The kept frames' poses against the truth: medians of the camera-centre error [mm] and the
  // rotation error [deg], after the job and as the priors gave them.
  double pose_mm = 0, pose_deg = 0, prior_pose_mm = 0, prior_pose_deg = 0;
  // Per frame: whether the job gave it descriptors (a keyframe: ModelConfig::keyframes_only).
  std::vector<std::uint8_t> described;
  // Per frame (with RunSpec::visibility): where each of its features truly lies, from the
  // renderer's z-buffer (diagnostic: which parts of the object the tracker reaches at all).
  struct FeatureTruth {
    Vec3 X = Vec3::Zero();  // world position of the surface under the feature's pixel
    bool on_object = false; // that surface is the object's (not the desk or the room)
    bool born = false;      // detected in this frame (its KLT chain starts here)
    bool kept = false;      // the frame store keeps this frame's pixels for the dense stage
    bool has_point = false; // its track got an SfM point and this observation is an inlier
    bool visible_next = false;  // the next view sees this surface point (not hidden, in the image)
    // When its chain ends though the next view sees it: what the tracker's LK (11 px window, 3
    // levels) gives again: 1 status lost, 2 forward-backward over 0.5 px, 3 passed both (so the
    // epipolar test dropped it), with the forward end's distance to the true projection.
    int relk = 0;
    float relk_err_px = 0;
    std::int32_t chain = -1;
    cv::Point2f px;
  };
  std::vector<std::vector<FeatureTruth>> feature_truth;
};


struct RunSpec {
  CaptureSpec capture;
  double slice_ms = 3;             // the firmware's background slice
  std::size_t arena_bytes = 64u << 20;  // the emulator board's modeling arena
  bool segment = true;             // desk segmentation around the object, as the firmware does it
  model::PoseMode poses = model::PoseMode::prior;
  // The clock of the slices' deadlines and of the job's stage and lateness figures. Thread CPU
  // measures the job's own work, the same on an idle or a shared machine; wall adds whatever
  // the host's other processes take (preemption inside a unit counts as lateness).
  bool cpu_clock = true;
  // Tests: a clock of their own instead (every reading may advance it), and the lateness a
  // slice may have before it counts as late (RunResult::late_slices).
  Budget::NowFn clock = nullptr;
  const void* clock_ctx = nullptr;
  std::uint64_t late_slack_us = 450;
  void (*tune)(model::ModelConfig&) = nullptr;  // bench experiments: changes to the firmware's configuration
  int keep_frames = 0;             // frames the store keeps for the dense stage (0: the firmware's)
  // Diagnostic: true-surface samples whose visibility from the capture is recorded.
  const std::vector<pc::OrientedPoint>* visibility = nullptr;
};

// The z-buffer test of Visibility for the view just rendered.
inline void record_visibility(const emu::Renderer& r, const Pose3& camera_world, bool kept,
                              const std::vector<pc::OrientedPoint>& samples, std::vector<Visibility>& vis) {
  const CameraModel& c = r.camera();
  const Pose3 to_cam = camera_world.inverse();
  const Vec3 eye = camera_world.translation();
  const auto depth = r.depth();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Vec3 x(samples[i].x, samples[i].y, samples[i].z), n(samples[i].nx, samples[i].ny, samples[i].nz);
    const Vec3 p = to_cam * x;
    if (p.z() < emu::Renderer::kNear) continue;
    const double cosang = n.dot((eye - x).normalized());
    if (cosang <= 0) continue;
    const int u = static_cast<int>(std::lround(c.fx * p.x() / p.z() + c.cx));
    const int v = static_cast<int>(std::lround(c.fy * p.y() / p.z() + c.cy));
    if (u < 0 || v < 0 || u >= c.width || v >= c.height) continue;
    if (depth[static_cast<std::size_t>(v * c.width + u)] < p.z() - 0.003) continue;  // hidden
    ++vis[i].views;
    if (!kept) continue;
    ++vis[i].kept;
    vis[i].best_deg = std::min(vis[i].best_deg, static_cast<float>(rad2deg(std::acos(std::clamp(cosang, -1.0, 1.0)))));
  }
}

// The true positions of frame `f`'s features just tracked (RunResult::feature_truth).
inline void record_features(const emu::Renderer& r, const emu::StudioScene& S, const Pose3& camera_world, bool kept,
                            const model::FrameFeatures& feats, std::int32_t& max_chain,
                            std::vector<RunResult::FeatureTruth>* prev, std::vector<RunResult::FeatureTruth>& out,
                            const cv::Mat* prev_gray = nullptr, const cv::Mat* gray = nullptr) {
  const CameraModel& c = r.camera();
  const auto depth = r.depth();
  if (prev) {
    const Pose3 to_cam = camera_world.inverse();
    for (RunResult::FeatureTruth& t : *prev) {
      if (!t.on_object) continue;
      const Vec3 p = to_cam * t.X;
      if (p.z() < emu::Renderer::kNear) continue;
      const int u = static_cast<int>(std::lround(c.fx * p.x() / p.z() + c.cx));
      const int v = static_cast<int>(std::lround(c.fy * p.y() / p.z() + c.cy));
      if (u < 0 || v < 0 || u >= c.width || v >= c.height) continue;
      t.visible_next = depth[static_cast<std::size_t>(v * c.width + u)] >= p.z() - 0.003;
    }
    if (prev_gray && gray) {
      std::vector<std::int32_t> chains(feats.chain.begin(), feats.chain.end());
      std::sort(chains.begin(), chains.end());
      std::vector<cv::Point2f> from, truth;
      std::vector<std::size_t> which;
      for (std::size_t j = 0; j < prev->size(); ++j) {
        const RunResult::FeatureTruth& t = (*prev)[j];
        if (!t.on_object || !t.visible_next || std::binary_search(chains.begin(), chains.end(), t.chain)) continue;
        const Vec3 p = to_cam * t.X;
        from.push_back(t.px);
        truth.emplace_back(static_cast<float>(c.fx * p.x() / p.z() + c.cx), static_cast<float>(c.fy * p.y() / p.z() + c.cy));
        which.push_back(j);
      }
      if (!from.empty()) {
        std::vector<cv::Point2f> to, back;
        std::vector<std::uint8_t> s1, s2;
        const cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
        cv::calcOpticalFlowPyrLK(*prev_gray, *gray, from, to, s1, cv::noArray(), cv::Size(11, 11), 3, tc);
        cv::calcOpticalFlowPyrLK(*gray, *prev_gray, to, back, s2, cv::noArray(), cv::Size(11, 11), 3, tc);
        for (std::size_t k = 0; k < which.size(); ++k) {
          RunResult::FeatureTruth& t = (*prev)[which[k]];
          const cv::Point2f d = back[k] - from[k], e = to[k] - truth[k];
          t.relk = !s1[k] || !s2[k] ? 1 : d.dot(d) > 0.25f ? 2 : 3;
          t.relk_err_px = std::sqrt(e.dot(e));
        }
      }
    }
  }
  const auto ids = r.instance_ids();
  const auto view = S.view();
  std::int32_t seen = max_chain;
  out.assign(feats.px.size(), {});
  for (std::size_t j = 0; j < feats.px.size(); ++j) {
    RunResult::FeatureTruth& t = out[j];
    const int u = std::clamp(static_cast<int>(std::lround(feats.px[j].x)), 0, c.width - 1);
    const int v = std::clamp(static_cast<int>(std::lround(feats.px[j].y)), 0, c.height - 1);
    const std::size_t k = static_cast<std::size_t>(v * c.width + u);
    const std::uint16_t id = ids[k];
    t.on_object = id > 0 && view.instances[id - 1u].is_object && std::isfinite(depth[k]);
    if (t.on_object) {
      const double z = depth[k];
      t.X = camera_world * Vec3((feats.px[j].x - c.cx) / c.fx * z, (feats.px[j].y - c.cy) / c.fy * z, z);
    }
    t.born = feats.chain[j] > seen;
    t.chain = feats.chain[j];
    t.px = feats.px[j];
    t.kept = kept;
    max_chain = std::max(max_chain, feats.chain[j]);
  }
}

// After the run: which features' tracks got an SfM point (an inlier observation of it).
inline void mark_points(const model::Sfm& sfm, std::vector<std::vector<RunResult::FeatureTruth>>& ft) {
  const model::Tracks& T = sfm.tracks();
  for (std::size_t f = 0; f < ft.size() && f < T.track_of.size(); ++f)
    for (std::size_t j = 0; j < ft[f].size() && j < T.track_of[f].size(); ++j) {
      const std::int32_t t = T.track_of[f][j];
      if (t < 0 || !sfm.has_point(t)) continue;
      for (const model::Observation* o = T.begin(t); o != T.end(t); ++o)
        if (o->frame == static_cast<std::int32_t>(f) && o->feat == static_cast<std::int32_t>(j))
          ft[f][j].has_point = sfm.obs_ok(static_cast<std::size_t>(o - T.obs.data()));
    }
}

// The tracker's reach by height (fifths of the object's height): per stage, the object's
// features (over all frames) and the share of the true surface within 5 mm of one of them.
// Stages: any feature; one born there; one in a frame kept for the dense stage; one of those
// whose track has an SfM point (the dense stage's triangle corners); the model itself.
inline void print_feature_diagnosis(std::FILE* f, const emu::StudioScene& S, const std::vector<pc::OrientedPoint>& samples,
                                    const std::vector<std::vector<RunResult::FeatureTruth>>& ft,
                                    std::span<const pc::OrientedPoint> model_pts) {
  double top = S.table_z;
  for (const auto& q : samples) top = std::max(top, static_cast<double>(q.z));
  auto band = [&](double z) { return std::clamp(static_cast<int>(5 * (z - S.table_z) / std::max(1e-6, top - S.table_z)), 0, 4); };
  const char* names[4] = {"any feature", "born", "kept frame", "sfm point"};
  for (int stage = 0; stage < 5; ++stage) {
    std::vector<pc::OrientedPoint> pts;
    long count[5] = {};
    if (stage < 4) {
      for (const auto& frame : ft)
        for (const auto& t : frame) {
          if (!t.on_object) continue;
          if ((stage == 1 && !t.born) || (stage >= 2 && !t.kept) || (stage == 3 && !t.has_point)) continue;
          pc::OrientedPoint p;
          p.x = static_cast<float>(t.X.x()), p.y = static_cast<float>(t.X.y()), p.z = static_cast<float>(t.X.z());
          pts.push_back(p);
          ++count[band(t.X.z())];
        }
    } else {
      pts.assign(model_pts.begin(), model_pts.end());
      for (const auto& p : pts) ++count[band(p.z)];
    }
    const PointGrid grid(pts, 0.005);
    long n[5] = {}, c[5] = {};
    for (const auto& q : samples) {
      const int b = band(q.z);
      ++n[b];
      c[b] += grid.any_within(Vec3(q.x, q.y, q.z), 0.005);
    }
    std::fprintf(f, "  reach of %-12s", stage < 4 ? names[stage] : "model");
    for (int b = 0; b < 5; ++b)
      std::fprintf(f, " %d-%d%%: %7ld pts %5.1f%%;", 20 * b, 20 * b + 20, count[b], n[b] ? 100.0 * static_cast<double>(c[b]) / static_cast<double>(n[b]) : 0.0);
    std::fprintf(f, "\n");
  }
  // Where the KLT chains on the object end, by height: of the features in a frame whose chain
  // does not go on into the next frame, those whose surface the next view still sees (lost by
  // the tracker) and the rest (hidden or out of the image); and the chains' mean length.
  long lost[5] = {}, hidden[5] = {}, carried[5] = {}, births[5] = {}, relk[5][4] = {};
  std::vector<float> err[5];
  for (std::size_t i = 0; i + 1 < ft.size(); ++i) {
    std::vector<std::int32_t> next;
    for (const auto& t : ft[i + 1]) next.push_back(t.chain);
    std::sort(next.begin(), next.end());
    for (const auto& t : ft[i]) {
      if (!t.on_object) continue;
      const int b = band(t.X.z());
      births[b] += t.born;
      if (std::binary_search(next.begin(), next.end(), t.chain)) ++carried[b];
      else if (t.visible_next) {
        ++lost[b];
        ++relk[b][t.relk];
        if (t.relk == 3) err[b].push_back(t.relk_err_px);
      }
      else ++hidden[b];
    }
  }
  std::fprintf(f, "  chains ending          ");
  for (int b = 0; b < 5; ++b)
    std::fprintf(f, " %d-%d%%: %5ld carried %5ld lost %5ld hidden, %4.1f frames;", 20 * b, 20 * b + 20, carried[b], lost[b], hidden[b],
                 births[b] ? static_cast<double>(carried[b] + lost[b] + hidden[b]) / static_cast<double>(births[b]) : 0.0);
  std::fprintf(f, "\n  lost chains, LK again ");
  for (int b = 0; b < 5; ++b) {
    std::vector<double> e(err[b].begin(), err[b].end());
    std::fprintf(f, " %d-%d%%: status %ld fb %ld passed %ld (err median %.2f px);", 20 * b, 20 * b + 20, relk[b][1], relk[b][2],
                 relk[b][3], quantile(e, 0.5));
  }
  std::fprintf(f, "\n");
}

// Where the coverage is lost: the uncovered share of the true surface by height above the desk
// (fifths of the object's height), by the direction of its normal, by how many kept views see
// it and by its best viewing angle. Printed to `f`.
inline void print_coverage_diagnosis(std::FILE* f, const emu::StudioScene& S, const std::vector<pc::OrientedPoint>& samples,
                                     const std::vector<Visibility>& vis, std::span<const pc::OrientedPoint> pts) {
  const PointGrid grid(pts, 0.005);
  double top = S.table_z;
  for (const auto& q : samples) top = std::max(top, static_cast<double>(q.z));
  struct Bin {
    const char* name;
    long n = 0, covered = 0;
  };
  Bin height[5] = {{"0-20%"}, {"20-40%"}, {"40-60%"}, {"60-80%"}, {"80-100%"}};
  Bin normal[3] = {{"up"}, {"side"}, {"down"}};
  Bin kept[4] = {{"0"}, {"1"}, {"2-3"}, {"4+"}};
  Bin any[4] = {{"0"}, {"1"}, {"2-3"}, {"4+"}};
  // The surface no kept view sees, by height and normal ("covered" there: seen by some frame).
  Bin unseen_height[5] = {{"0-20%"}, {"20-40%"}, {"40-60%"}, {"60-80%"}, {"80-100%"}};
  Bin unseen_normal[3] = {{"up"}, {"side"}, {"down"}};
  Bin angle[4] = {{"<45"}, {"45-65"}, {"65-78"}, {">78"}};
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& q = samples[i];
    const bool c = grid.any_within(Vec3(q.x, q.y, q.z), 0.005);
    const int hb = std::clamp(static_cast<int>(5 * (q.z - S.table_z) / std::max(1e-6, top - S.table_z)), 0, 4);
    const int nb = q.nz > 0.7f ? 0 : q.nz < -0.7f ? 2 : 1;
    const int k = vis.empty() ? 0 : vis[i].kept;
    const int kb = k == 0 ? 0 : k == 1 ? 1 : k <= 3 ? 2 : 3;
    const int v = vis.empty() ? 0 : vis[i].views;
    const int vb = v == 0 ? 0 : v == 1 ? 1 : v <= 3 ? 2 : 3;
    const float a = vis.empty() ? 90 : vis[i].best_deg;
    const int ab = a < 45 ? 0 : a < 65 ? 1 : a < 78 ? 2 : 3;
    for (Bin* b : {&height[hb], &normal[nb], &kept[kb], &any[vb], &angle[ab]}) ++b->n, b->covered += c;
    if (k == 0)
      for (Bin* b : {&unseen_height[hb], &unseen_normal[nb]}) ++b->n, b->covered += v > 0;
  }
  const double N = static_cast<double>(std::max<std::size_t>(1, samples.size()));
  auto line = [&](const char* what, const Bin* b, int count) {
    std::fprintf(f, "  coverage by %-12s", what);
    for (int k = 0; k < count; ++k)
      std::fprintf(f, " %s: %4.1f%% of surface, %5.1f%% covered;", b[k].name, 100.0 * static_cast<double>(b[k].n) / N,
                   b[k].n ? 100.0 * static_cast<double>(b[k].covered) / static_cast<double>(b[k].n) : 0.0);
    std::fprintf(f, "\n");
  };
  line("height", height, 5);
  line("normal", normal, 3);
  if (vis.empty()) return;
  line("kept views", kept, 4);
  line("any views", any, 4);
  line("best angle", angle, 4);
  std::fprintf(f, "  of the surface no kept view sees (\"covered\": some frame sees it):\n");
  line("height", unseen_height, 5);
  line("normal", unseen_normal, 3);
}

// Renders the capture and feeds the firmware's streaming job frame by frame (the job tracks
// each as it arrives, in slices), then finishes the capture and runs the job to the end. The
// frame store and every job container live in one arena of the board's modeling size.
inline RunResult run_capture(const emu::StudioScene& S, const RunSpec& spec) {
  RunResult out;
  const CameraModel& cam = emu::kEmulatorBoard.camera;
  const std::vector<Pose3> poses = ring_capture(S.object_centre(), spec.capture);
  const std::vector<Prior> priors = perturbed_priors(poses, spec.capture);
  out.views = static_cast<int>(poses.size());
  std::vector<std::uint8_t> buf(spec.arena_bytes);
  Arena arena("modeling", buf.data(), buf.size());
  fw::FrameStore store;
  fw::ModelingConfig fc;
  fc.K = model::Intrinsics{cam.fx, cam.fy, cam.cx, cam.cy};
  fc.width = cam.width;
  fc.height = cam.height;
  fc.max_frames = out.views;
  fc.segment = spec.segment;
  if (spec.keep_frames > 0) fc.keep_frames = spec.keep_frames;
  fc.poses = spec.poses;
  fc.object = S.object_centre();
  if (Status st = store.reset(arena, cam.width, cam.height, out.views, fc.keep_frames); !st) {
    out.status = st;
    return out;
  }
  model::ModelConfig mc = fw::streaming_model_config(fc);
  if (spec.tune) spec.tune(mc);
  model::ModelJob job(store, arena, std::move(mc));
  if (spec.visibility) out.visibility.assign(spec.visibility->size(), Visibility{});
  emu::Renderer renderer(cam);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(cam.width) * cam.height * 3);
  const auto slice = static_cast<std::uint64_t>(spec.slice_ms * 1000);
  const Budget::NowFn clock = spec.clock ? spec.clock : spec.cpu_clock ? thread_cpu_us : wall_us;
  const void* const clock_ctx = spec.clock ? spec.clock_ctx : nullptr;
  StepState st = StepState::running;
  std::int32_t max_chain = -1;  // diagnostic: the last KLT chain seen (record_features)
  cv::Mat prev_gray;            // diagnostic: the previous view in grey (record_features)
  auto run_slices = [&](bool until_waiting) {
    const double c0 = thread_cpu_s();
    const auto w0 = wall_us(nullptr);
    do {
      const std::uint64_t deadline = clock(clock_ctx) + slice;
      st = job.step(Budget{clock, clock_ctx, deadline});
      ++out.slices;
      const bool late = clock(clock_ctx) > deadline + spec.late_slack_us;
      out.late_slices += late;
      out.late_capture_slices += late && job.capture_open();
    } while (st == StepState::running && !(until_waiting && job.waiting()));
    out.cpu_s += thread_cpu_s() - c0;
    out.wall_s += static_cast<double>(wall_us(nullptr) - w0) * 1e-6;
  };
  for (int i = 0; i < out.views && st == StepState::running; ++i) {
    emu::RenderOptions ro;
    ro.noise_seed = spec.capture.seed * 1000003ull + static_cast<std::uint64_t>(i);
    if (Status r = renderer.render(S.view(), poses[static_cast<std::size_t>(i)], rgb.data(), ro); !r) {
      out.status = r;
      return out;
    }
    if (spec.visibility)
      record_visibility(renderer, poses[static_cast<std::size_t>(i)], i % store.kept_every() == 0,
                        *spec.visibility, out.visibility);
    Status a = store.add(rgb.data(), cam.width, cam.height, job.summary().frames);
    if (a) a = job.add_pose(priors[static_cast<std::size_t>(i)].R, priors[static_cast<std::size_t>(i)].t);
    if (!a) {
      out.status = a;
      return out;
    }
    run_slices(true);  // the arm moves to the next view meanwhile
    if (spec.visibility && st == StepState::running)
      if (const model::FrameFeatures* ff = job.frame_features(i)) {
        out.feature_truth.emplace_back();
        const std::size_t n = out.feature_truth.size();
        cv::Mat gray;
        cv::cvtColor(cv::Mat(cam.height, cam.width, CV_8UC3, rgb.data()), gray, cv::COLOR_RGB2GRAY);
        record_features(renderer, S, poses[static_cast<std::size_t>(i)], i % store.kept_every() == 0, *ff, max_chain,
                        n > 1 ? &out.feature_truth[n - 2] : nullptr, out.feature_truth.back(),
                        prev_gray.empty() ? nullptr : &prev_gray, &gray);
        prev_gray = gray;
      }
  }
  job.end_capture();
  const double c_before = out.cpu_s, w_before = out.wall_s;
  if (st == StepState::running) run_slices(false);
  out.after_last_cpu_s = out.cpu_s - c_before;
  out.after_last_wall_s = out.wall_s - w_before;
  out.summary = job.summary();
  out.registered = out.summary.registered;
  out.worst_late_ms = out.summary.max_late_us * 1e-3;
  out.worst_late_stage = out.summary.max_late_stage;
  out.deferred_units = out.summary.deferred_units;
  out.high_water_mib = static_cast<double>(arena.high_water()) / (1 << 20);
  out.capacity_mib = static_cast<double>(arena.capacity()) / (1 << 20);
  if (st == StepState::failed) {
    out.status = job.error();
    return out;
  }
  if (spec.visibility && job.structure()) mark_points(*job.structure(), out.feature_truth);
  if (const model::Sfm* sfm = job.structure()) {
    std::vector<double> mm, deg, pmm, pdeg;
    auto errs = [&](const Mat3& R, const Vec3& t, const Pose3& truth, std::vector<double>& m, std::vector<double>& d) {
      m.push_back((-R.transpose() * t - truth.translation()).norm() * 1e3);
      d.push_back(rad2deg(Eigen::AngleAxisd(R * truth.linear()).angle()));
    };
    for (int f = 0; f < out.views; ++f) {
      if (!store.keeps(f) || !sfm->registered(f)) continue;
      const Pose3& truth = poses[static_cast<std::size_t>(f)];
      errs(sfm->camera(f).R, sfm->camera(f).t, truth, mm, deg);
      errs(priors[static_cast<std::size_t>(f)].R, priors[static_cast<std::size_t>(f)].t, truth, pmm, pdeg);
    }
    out.pose_mm = quantile(mm, 0.5), out.pose_deg = quantile(deg, 0.5);
    out.prior_pose_mm = quantile(pmm, 0.5), out.prior_pose_deg = quantile(pdeg, 0.5);
  }
  for (int f = 0; f < out.views; ++f) {
    const model::FrameFeatures* ff = job.frame_features(f);
    out.described.push_back(ff && std::find(ff->has_desc.begin(), ff->has_desc.end(), 1) != ff->has_desc.end());
  }
  out.model.assign(job.points().begin(), job.points().end());
  out.points = static_cast<long>(out.model.size());
  return out;
}

// The shared data folder (MAGPIE_DATA overrides it).
inline std::string data_dir() {
  if (const char* e = std::getenv("MAGPIE_DATA"); e && *e) return e;
  return std::string(MAGPIE_SOURCE_DIR) + "/../shared/data";
}

// The objects the modeling benches run: every YCB scan in the data folder (a folder holding
// textured.obj), in name order, then the built-in box, can and bottle. Says SKIPPED when it
// finds no scan.
inline std::vector<std::string> bench_objects() {
  std::vector<std::string> objects;
  const std::string ycb = data_dir() + "/ycb";
  std::error_code ec;
  if (std::filesystem::is_directory(ycb, ec))
    for (const auto& e : std::filesystem::directory_iterator(ycb, ec))
      if (std::filesystem::exists(e.path() / "textured.obj")) objects.push_back(e.path().string());
  std::sort(objects.begin(), objects.end());
  if (objects.empty()) std::printf("SKIPPED: YCB objects not found at %s (built-in objects only)\n", ycb.c_str());
  for (const char* b : {"builtin:box", "builtin:can", "builtin:bottle"}) objects.emplace_back(b);
  return objects;
}

// A YCB folder (textured.obj inside) or "builtin:NAME", standing on the emulator's desk.
inline Result<std::unique_ptr<emu::StudioScene>> load_scene(const std::string& spec, std::uint64_t seed) {
  Result<mesh::Mesh> m = spec.rfind("builtin:", 0) == 0 ? mesh::make_builtin(std::string_view(spec).substr(8), seed)
                                                         : mesh::load_obj(spec + "/textured.obj");
  if (!m) return m.error();
  return emu::make_studio_scene(std::move(*m), seed);
}

}  // namespace magpie::rendered
