// Incremental structure from motion with known intrinsics (issue 4 §3):
//  --poses none : two-view start (essential matrix + recoverPose on the best-scoring pair),
//                 growth by PnP RANSAC + LM refinement, multi-view triangulation of new tracks,
//                 Huber bundle adjustment on a geometric schedule, outlier filtering.
//  --poses prior: given poses are metric initial values and soft priors (centre, rotation) in
//                 every adjustment, which hold the gauge; triangulate, then adjust everything.
//  --poses known: given poses are kept; only the points are triangulated and adjusted.
// step(budget) works until the budget's deadline in small units (one start-pair candidate,
// one view registered, a chunk of tracks triangulated, a chunk of a bundle adjustment) so a
// job can spread it over ticks.
#pragma once
#include <memory_resource>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "algo/core/budget.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/scratch_scope.hpp"
#include "algo/model/track_builder.hpp"

namespace magpie::model {

struct SfmParams {
  int min_init_inliers = 80;
  double min_init_angle_deg = 3.0;
  double pnp_px = 2.0;
  int min_pnp_inliers = 25;
  int stall_pnp_inliers = 12;   // gate used only when no view reaches min_pnp_inliers (wide-baseline rings)
  double tri_min_angle_deg = 1.5;
  double max_reproj_px = 1.0;   // observations beyond this are outliers after each adjustment (~3 sigma of ~0.3 px corners; templeRing: 1.5 -> 1.0 px with the knee below: 0.204 -> 0.137 deg)
  int ba_iterations = 12;
  int final_ba_iterations = 40;
  // An adjustment stops when its cost falls by less than this fraction: 1e-7 ran nearly every
  // iteration for nothing (templeRing: same poses at 1e-5, SfM + refine 4.0 -> 2.5 s).
  double ba_rel_tolerance = 1e-5;
  double huber_px = 0.3;        // Huber knee: the corners are good to ~0.3 px, so beyond that weigh down (templeRing: 0.5 -> 0.3 px: 0.204 -> 0.171 deg alone)
  double global_ba_growth = 1.15;  // adjust everything when the model grew by this factor
  double prior_gate_px = 12;    // --poses prior: first triangulation and adjustment accept this much (arm priors are off by mm and tenths of a degree)
  // --poses prior: each camera's prior pose is a soft constraint in every adjustment (sigma of
  // the centre and of the rotation, weighed against reprojection residuals of prior_sigma_px),
  // which fixes the gauge metrically; with the gauge free and a similarity fitted afterwards a
  // one-sided arc let the structure drift (rendered soup can, 60 views, exact priors: 1.05 / 9.6
  // mm median / p90 before, 0.37 / 2.1 mm with the priors; known poses 0.16 / 0.52 mm).
  // A sigma <= 0 turns the priors off (one camera fixed, then the similarity realignment); a
  // second pass that takes a --poses none result as "priors" in arbitrary units should do so.
  double prior_centre_sigma_m = 0.002;
  double prior_rot_sigma_deg = 0.3;
  double prior_sigma_px = 0.3;  // the corners' noise, as for huber_px
  bool prior_realign = false;   // also fit the similarity after adjusting with priors (no help measured: soup 0.41 -> 0.34 mm median, box 0.38 -> 0.67)
};

enum class PoseMode { none, prior, known };

struct SfmStats {
  int registered = 0;
  int points = 0;
  int observations_used = 0;
  double rms_px = 0;
  int ba_runs = 0;
  int init_a = -1, init_b = -1, init_inliers = 0;
  double init_angle_deg = 0;
};

class Sfm {
 public:
  Sfm(const Tracks& tracks, int frames, const Intrinsics& K, const SfmParams& p, std::pmr::memory_resource* mr);

  // Start from given poses (prior or known); `have` marks which frames carry one.
  void set_poses(const std::vector<Mat3>& R, const std::vector<Vec3>& t, const std::vector<bool>& have, PoseMode mode);
  // After set_poses (prior): only frames marked here take part in triangulation and the bundle
  // adjustments; the others keep their prior until the end and are then each placed on the
  // points they see (refine_pose with the prior). The adjustment's dense camera system is
  // 6 x cameras wide, so a long stream adjusts its kept frames only.
  void set_adjusted(const std::vector<bool>& in_ba);
  // After set_poses (prior): the soft priors are these poses instead of the starting ones (a
  // second pass starts from the first pass's poses but is held by the arm's).
  void set_priors(const std::vector<Mat3>& R, const std::vector<Vec3>& t);

  // One unit of work. done when every view that can be registered is, failed with an Error
  // (too_few_views / no_texture with the measured cause) when no start pair exists.
  StepState step(const Budget& budget);
  const Error& error() const { return error_; }

  bool registered(int f) const { return registered_[static_cast<std::size_t>(f)] != 0; }
  const BaCamera& camera(int f) const { return cams_[static_cast<std::size_t>(f)]; }
  bool has_point(int t) const { return has_X_[static_cast<std::size_t>(t)] != 0; }
  const Vec3& point(int t) const { return X_[static_cast<std::size_t>(t)]; }
  bool obs_ok(std::size_t k) const { return obs_ok_[k] != 0; }
  const SfmStats& stats() const { return stats_; }
  const Tracks& tracks() const { return tracks_; }

 private:
  enum class Phase { start, grow, final_ba, done, failed };
  // Work queued behind the current unit, done in order before the phase goes on.
  enum class Op { adjust_short, adjust_final, filter, triangulate_all, align_to_prior, tighten_gate, resect };
  // A bundle adjustment in progress: its problem lives in scratch memory of the arena until it
  // finishes (nothing else allocates from the arena meanwhile: SfM runs after capture).
  struct Adjusting {
    explicit Adjusting(std::pmr::memory_resource* mr) : scope(mr), cam_of(mr), pt_of(mr), cams(mr), pts(mr), obs(mr), priors(mr) {}
    ScratchScope scope;  // first member: rewinds the arena after everything below is gone
    std::pmr::vector<int> cam_of, pt_of;
    std::pmr::vector<BaCamera> cams;
    std::pmr::vector<Vec3> pts;
    std::pmr::vector<BaObs> obs;
    std::pmr::vector<BaPrior> priors;
    std::optional<BundleAdjuster> ba;
  };
  struct StartCandidate {
    int a, b, n;
  };
  void unit(const Budget& budget);
  bool start_candidates();
  void try_candidate(const StartCandidate& c);
  bool finish_initialise();
  bool register_next();
  void triangulate_tracks_of(int frame);
  bool triangulate(int t);
  void begin_adjust(int iterations);
  void end_adjust();
  void filter_observations();
  void align_to_prior();
  void resect(int frame);
  void push(Op op) { ops_.push_back(op); }
  bool priors_in_ba() const {
    return mode_ == PoseMode::prior && p_.prior_centre_sigma_m > 0 && p_.prior_rot_sigma_deg > 0;
  }

  std::vector<Op> ops_;
  double gate_px_ = 0;  // reprojection gate in use (p_.max_reproj_px, or looser on arm priors)
  std::vector<Vec3> prior_centre_;  // camera centres of the prior poses (prior mode)
  std::vector<Mat3> prior_R_;
  std::vector<std::uint8_t> has_prior_;
  std::vector<int> resect_;  // frames left out of the adjustments, placed at the end
  std::size_t op_pos_ = 0;   // progress inside the front op (tracks triangulated)
  std::optional<Adjusting> adjusting_;
  std::vector<StartCandidate> cand_;
  std::size_t cand_next_ = 0;
  double best_score_ = -1;
  Mat3 bestR_ = Mat3::Identity();
  Vec3 bestt_ = Vec3::Zero();

  const Tracks& tracks_;
  int frames_;
  Intrinsics K_;
  SfmParams p_;
  std::pmr::memory_resource* mr_;
  PoseMode mode_ = PoseMode::none;
  Phase phase_ = Phase::start;
  std::pmr::vector<BaCamera> cams_;
  std::pmr::vector<std::uint8_t> registered_;
  std::pmr::vector<int> tried_at_;  // points in the model when registration last failed
  std::pmr::vector<Vec3> X_;
  std::pmr::vector<std::uint8_t> has_X_;
  std::pmr::vector<std::uint8_t> obs_ok_;
  int last_ba_registered_ = 0;
  int fixed_frame_ = -1;
  SfmStats stats_;
  Error error_;
};

}  // namespace magpie::model
