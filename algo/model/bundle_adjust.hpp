// Bundle adjustment: Levenberg-Marquardt over camera poses (R, t with x_cam = R X + t) and 3D
// points, minimising Huber-robust pixel reprojection error. The normal equations are reduced to
// the cameras by the Schur complement (points are eliminated block by block), so the dense solve
// is 6 x cameras wide; all buffers come from the given memory resource.
// BundleAdjuster is the resumable form: step(budget) works in chunks (observations for the
// linearisation and the cost, points for the Schur complement and back-substitution, one 6-wide
// block column for the Cholesky factorisation) and checks the deadline between chunks, so one
// adjustment of 134 cameras never holds the background slot for more than a chunk.
#pragma once
#include <memory_resource>
#include <span>

#include "algo/core/budget.hpp"

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/model/features.hpp"

namespace magpie::model {

struct BaCamera {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  bool fixed = false;  // gauge: at least one camera should be fixed
};

struct BaObs {
  std::int32_t cam;
  std::int32_t point;
  Vec2 uv;  // measured pixel
};

// A soft prior on one camera (camera frame as BaCamera): its centre C = -R^T t and rotation.
// The residuals are (C - centre) * centre_w and log(R R_prior^T) * rot_w, in pixel-equivalent
// units so that they add to the reprojection cost as they stand (centre_w = sigma_px /
// sigma_centre [px/m], rot_w = sigma_px / sigma_rot [px/rad]); a weight of 0 leaves it out.
struct BaPrior {
  Mat3 R = Mat3::Identity();
  Vec3 centre = Vec3::Zero();
  double centre_w = 0, rot_w = 0;
};

struct BaOptions {
  int max_iterations = 20;
  double huber_px = 1.0;
  double rel_tolerance = 1e-7;  // stop when the cost falls by less than this fraction
};

struct BaReport {
  int iterations = 0;
  double rms_before = 0, rms_after = 0;  // plain (non-robust) reprojection RMS [px]
  int observations = 0;
  int cameras_free = 0;
  double prior_cost = 0;  // final sum of squared pose-prior residuals [px^2 equivalent]
};

// Projects X through camera c; false when behind the camera.
inline bool project(const Intrinsics& K, const Mat3& R, const Vec3& t, const Vec3& X, Vec2& uv) {
  Vec3 p = R * X + t;
  if (p.z() <= 1e-9) return false;
  uv = Vec2(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
  return true;
}

// Residual (projection minus measurement) of X seen by cam, with its Jacobians for the left
// perturbation (w, dt): R <- exp(w) R, t <- t + dt (jc) and for the point (jp); false when X is
// behind the camera.
bool reprojection_jacobians(const Intrinsics& K, const BaCamera& cam, const Vec3& X, const Vec2& uv, Vec2& r,
                            Eigen::Matrix<double, 2, 6>& jc, Eigen::Matrix<double, 2, 3>& jp);

// Pose-only refinement (motion-only adjustment): cam moves, the points stay; Huber-weighted
// Gauss-Newton with an optional soft prior (weights as BaPrior's). For a view left out of a
// bundle adjustment, placed afterwards on the points it sees. Returns the iterations run.
int refine_pose(BaCamera& cam, std::span<const Vec3> X, std::span<const Vec2> uv, const Intrinsics& K,
                const BaPrior* prior, double huber_px, int iterations);

class BundleAdjuster {
 public:
  // The spans are adjusted in place when the adjustment finishes (accepted steps are copied in
  // as they are accepted). They and `mr` must outlive the adjuster; buffers come from `mr`.
  // `priors` is empty or one per camera; pose priors only add to the 6x6 camera blocks, so
  // the Schur structure is unchanged, and they fix the gauge (no camera need be fixed).
  BundleAdjuster(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs, const Intrinsics& K,
                 const BaOptions& opt, std::pmr::memory_resource* mr, std::span<const BaPrior> priors = {});
  StepState step(const Budget& budget);
  const BaReport& report() const { return rep_; }

 private:
  enum class Phase { cost0, linearise, schur, factor, solve, backsub, cost_new, decide, done };
  bool chunk();  // one chunk of the current phase; false when the adjustment is finished
  void begin_iteration();
  void add_priors();

  std::span<BaCamera> cams_;
  std::span<Vec3> pts_;
  std::span<const BaObs> obs_;
  std::span<const BaPrior> priors_;
  Intrinsics K_;
  BaOptions opt_;
  BaReport rep_;
  Phase phase_ = Phase::cost0;
  std::size_t pos_ = 0;  // progress inside the phase (observation, point or block column)
  int nv_ = 0, it_ = 0;
  double lambda_ = 1e-4;
  double cost_robust_ = 0, cost_plain_ = 0, new_robust_ = 0, new_plain_ = 0, new_prior_ = 0;
  int cost_n_ = 0, new_n_ = 0;
  bool factor_ok_ = true;
  std::pmr::vector<int> var_, pstart_, pidx_;
  std::pmr::vector<Eigen::Matrix<double, 6, 6>> U_;
  std::pmr::vector<Eigen::Matrix<double, 6, 1>> bc_;
  std::pmr::vector<Mat3> V_, Vinv_;
  std::pmr::vector<Vec3> bp_;
  std::pmr::vector<Eigen::Matrix<double, 6, 3>> W_;
  std::pmr::vector<std::uint8_t> valid_;
  std::pmr::vector<double> S_, rhs_, dc_;
  std::pmr::vector<BaCamera> cams_new_;
  std::pmr::vector<Vec3> pts_new_;
};

// Runs a BundleAdjuster to the end in one call.
Result<BaReport> bundle_adjust(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs,
                               const Intrinsics& K, const BaOptions& opt, std::pmr::memory_resource* mr,
                               std::span<const BaPrior> priors = {});

}  // namespace magpie::model
