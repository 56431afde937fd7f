#include "algo/model/bundle_adjust.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <vector>

namespace magpie::model {
namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6>;
using Mat63 = Eigen::Matrix<double, 6, 3>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

double huber(double r2, double d) {
  double r = std::sqrt(r2);
  return r <= d ? r2 : 2 * d * r - d * d;
}

struct Cost {
  double robust = 0, plain = 0;
  int n = 0;
};

Cost evaluate(std::span<const BaCamera> cams, std::span<const Vec3> pts, std::span<const BaObs> obs,
              const Intrinsics& K, double d) {
  Cost c;
  for (const BaObs& o : obs) {
    const BaCamera& cam = cams[static_cast<std::size_t>(o.cam)];
    Vec2 uv;
    if (!project(K, cam.R, cam.t, pts[static_cast<std::size_t>(o.point)], uv)) continue;
    double r2 = (uv - o.uv).squaredNorm();
    c.robust += huber(r2, d);
    c.plain += r2;
    ++c.n;
  }
  return c;
}

Vec3 centre_of(const BaCamera& c) { return -c.R.transpose() * c.t; }

// log(R R_prior^T) as a rotation vector: the rotation error in the world frame, which is the
// frame of the adjuster's left perturbation R <- exp(w) R.
Vec3 rot_error(const Mat3& R, const Mat3& Rp) {
  const Eigen::AngleAxisd aa(Mat3(R * Rp.transpose()));
  return aa.angle() * aa.axis();
}

// Sum of squared weighted prior residuals; plain least squares, as arm poses are Gaussian and
// never outliers in the way a mistracked corner is.
double prior_cost(std::span<const BaCamera> cams, std::span<const BaPrior> priors) {
  double c = 0;
  for (std::size_t i = 0; i < priors.size(); ++i) {
    const BaPrior& p = priors[i];
    if (cams[i].fixed) continue;
    if (p.centre_w > 0) c += (p.centre_w * (centre_of(cams[i]) - p.centre)).squaredNorm();
    if (p.rot_w > 0) c += (p.rot_w * rot_error(cams[i].R, p.R)).squaredNorm();
  }
  return c;
}

// Gauss-Newton terms of one pose prior into a camera block. With R' = exp(w) R and t' = t + dt
// the centre C = -R^T t moves by -R^T [t]x w - R^T dt; the rotation error moves by w (the
// inverse left Jacobian of log is I to within the square of a few milliradians).
void add_prior_terms(const BaPrior& p, const BaCamera& cam, Mat6& U, Vec6& b) {
  if (p.centre_w > 0) {
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = -cam.R.transpose() * skew(cam.t);
    J.rightCols<3>() = -cam.R.transpose();
    J *= p.centre_w;
    const Vec3 r = p.centre_w * (centre_of(cam) - p.centre);
    U.noalias() += J.transpose() * J;
    b.noalias() -= J.transpose() * r;
  }
  if (p.rot_w > 0) {
    const double w2 = p.rot_w * p.rot_w;
    U.topLeftCorner<3, 3>() += w2 * Mat3::Identity();
    b.head<3>() -= w2 * rot_error(cam.R, p.R);
  }
}

// The left perturbation applied to a camera.
BaCamera perturbed(const BaCamera& c, const Vec6& d) {
  BaCamera out = c;
  const Vec3 w = d.head<3>();
  const double ang = w.norm();
  const Mat3 dR = ang > 1e-15 ? Mat3(Eigen::AngleAxisd(ang, w / ang)) : Mat3::Identity();
  out.R = dR * c.R;
  out.t = c.t + d.tail<3>();
  return out;
}

}  // namespace

bool reprojection_jacobians(const Intrinsics& K, const BaCamera& cam, const Vec3& X, const Vec2& uv, Vec2& r,
                            Eigen::Matrix<double, 2, 6>& jc, Eigen::Matrix<double, 2, 3>& jp) {
  const Vec3 RX = cam.R * X;
  const Vec3 p = RX + cam.t;
  if (p.z() <= 1e-9) return false;
  const double iz = 1.0 / p.z();
  r = Vec2(K.fx * p.x() * iz + K.cx - uv.x(), K.fy * p.y() * iz + K.cy - uv.y());
  Mat23 Jproj;
  Jproj << K.fx * iz, 0, -K.fx * p.x() * iz * iz, 0, K.fy * iz, -K.fy * p.y() * iz * iz;
  jp.noalias() = Jproj * cam.R;
  jc.leftCols<3>() = -Jproj * skew(RX);
  jc.rightCols<3>() = Jproj;
  return true;
}

int refine_pose(BaCamera& cam, std::span<const Vec3> X, std::span<const Vec2> uv, const Intrinsics& K,
                const BaPrior* prior, double huber_px, int iterations) {
  auto cost = [&](const BaCamera& c) {
    double sum = 0;
    for (std::size_t i = 0; i < X.size(); ++i) {
      Vec2 q;
      if (project(K, c.R, c.t, X[i], q)) sum += huber((q - uv[i]).squaredNorm(), huber_px);
    }
    if (prior) sum += prior_cost(std::span<const BaCamera>(&c, 1), std::span<const BaPrior>(prior, 1));
    return sum;
  };
  double c0 = cost(cam), lambda = 1e-4;
  int it = 0;
  for (; it < iterations; ++it) {
    Mat6 U = Mat6::Zero();
    Vec6 b = Vec6::Zero();
    for (std::size_t i = 0; i < X.size(); ++i) {
      Vec2 r;
      Mat26 jc;
      Mat23 jp;
      if (!reprojection_jacobians(K, cam, X[i], uv[i], r, jc, jp)) continue;
      const double rn = r.norm();
      const double w = rn <= huber_px ? 1.0 : huber_px / rn;
      U.noalias() += w * jc.transpose() * jc;
      b.noalias() -= w * jc.transpose() * r;
    }
    if (prior) add_prior_terms(*prior, cam, U, b);
    for (int d = 0; d < 6; ++d) U(d, d) += lambda * U(d, d) + 1e-9;
    const Vec6 step = U.ldlt().solve(b);
    const BaCamera next = perturbed(cam, step);
    const double c1 = cost(next);
    if (!(c1 < c0)) {
      lambda *= 10;
      if (lambda > 1e6) break;
      continue;
    }
    const double gain = (c0 - c1) / std::max(c0, 1e-300);
    cam.R = next.R;
    cam.t = next.t;
    c0 = c1;
    lambda = std::max(lambda / 3, 1e-9);
    if (gain < 1e-6) break;
  }
  return it;
}

// Work per chunk between deadline checks: about 0.1-0.3 ms each on this machine.
constexpr std::size_t kObsChunk = 4096;
constexpr std::size_t kPointChunk = 1024;
constexpr long kSchurBlocksPerChunk = 6000;  // 6x6 block products in the Schur complement

BundleAdjuster::BundleAdjuster(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs,
                               const Intrinsics& K, const BaOptions& opt, std::pmr::memory_resource* mr,
                               std::span<const BaPrior> priors)
    : cams_(cams), pts_(points), obs_(obs), priors_(priors.size() == cams.size() ? priors : std::span<const BaPrior>()),
      K_(K), opt_(opt),
      var_(cams.size(), -1, mr), pstart_(points.size() + 1, 0, mr), pidx_(obs.size(), 0, mr),
      U_(mr), bc_(mr), V_(points.size(), mr), Vinv_(points.size(), mr), bp_(points.size(), mr),
      W_(obs.size(), mr), valid_(obs.size(), 0, mr), S_(mr), rhs_(mr), dc_(mr),
      cams_new_(cams.begin(), cams.end(), mr), pts_new_(points.begin(), points.end(), mr) {
  for (std::size_t i = 0; i < cams.size(); ++i)
    if (!cams[i].fixed) var_[i] = nv_++;
  rep_.cameras_free = nv_;
  rep_.observations = static_cast<int>(obs.size());
  // Observations grouped by point (CSR).
  for (const BaObs& o : obs) ++pstart_[static_cast<std::size_t>(o.point) + 1];
  for (std::size_t j = 0; j < points.size(); ++j) pstart_[j + 1] += pstart_[j];
  std::pmr::vector<int> fill(pstart_.begin(), pstart_.end() - 1, mr);
  for (std::size_t k = 0; k < obs.size(); ++k)
    pidx_[static_cast<std::size_t>(fill[static_cast<std::size_t>(obs[k].point)]++)] = static_cast<int>(k);
  const std::size_t n = static_cast<std::size_t>(6 * nv_);
  U_.resize(static_cast<std::size_t>(nv_));
  bc_.resize(static_cast<std::size_t>(nv_));
  S_.resize(n * n);
  rhs_.resize(n);
  dc_.resize(n);
}

StepState BundleAdjuster::step(const Budget& budget) {
  do {
    if (!chunk()) {
      phase_ = Phase::done;
      rep_.iterations = it_;
      rep_.rms_after = cost_n_ ? std::sqrt(cost_plain_ / cost_n_) : 0;
      return StepState::done;
    }
  } while (!budget.expired());
  return StepState::running;
}

void BundleAdjuster::begin_iteration() {
  phase_ = Phase::schur;
  pos_ = 0;
}

// Gauss-Newton terms of the pose priors, into the camera blocks only (the Schur structure stays).
void BundleAdjuster::add_priors() {
  for (std::size_t i = 0; i < priors_.size(); ++i) {
    const int ci = var_[i];
    if (ci < 0) continue;
    add_prior_terms(priors_[i], cams_[i], U_[static_cast<std::size_t>(ci)], bc_[static_cast<std::size_t>(ci)]);
  }
}

bool BundleAdjuster::chunk() {
  const std::size_t nobs = obs_.size(), npt = pts_.size();
  const Eigen::Index n = 6 * nv_;
  Eigen::Map<Eigen::MatrixXd> S(S_.data(), n, n);
  Eigen::Map<Eigen::VectorXd> rhs(rhs_.data(), n), dc(dc_.data(), n);
  switch (phase_) {
    case Phase::cost0:
    case Phase::cost_new: {
      const bool first = phase_ == Phase::cost0;
      if (pos_ == 0) new_robust_ = new_plain_ = 0, new_n_ = 0;
      std::span<const BaCamera> cams = first ? std::span<const BaCamera>(cams_) : std::span<const BaCamera>(cams_new_);
      std::span<const Vec3> pts = first ? std::span<const Vec3>(pts_) : std::span<const Vec3>(pts_new_);
      Cost c = evaluate(cams, pts, obs_.subspan(pos_, std::min(kObsChunk, nobs - pos_)), K_, opt_.huber_px);
      new_robust_ += c.robust;
      new_plain_ += c.plain;
      new_n_ += c.n;
      pos_ = std::min(nobs, pos_ + kObsChunk);
      if (pos_ < nobs) return true;
      pos_ = 0;
      new_prior_ = prior_cost(cams, priors_);
      new_robust_ += new_prior_;
      if (first) {
        rep_.prior_cost = new_prior_;
        cost_robust_ = new_robust_, cost_plain_ = new_plain_, cost_n_ = new_n_;
        rep_.rms_before = cost_n_ ? std::sqrt(cost_plain_ / cost_n_) : 0;
        if (opt_.max_iterations <= 0) return false;
        phase_ = Phase::linearise;
      } else {
        phase_ = Phase::decide;
      }
      return true;
    }
    case Phase::linearise: {
      if (pos_ == 0) {
        for (auto& u : U_) u.setZero();
        for (auto& b : bc_) b.setZero();
        for (auto& v : V_) v.setZero();
        for (auto& b : bp_) b.setZero();
      }
      const std::size_t end = std::min(nobs, pos_ + kObsChunk);
      for (std::size_t k = pos_; k < end; ++k) {
        const BaObs& o = obs_[k];
        Vec2 r;
        Mat26 Jc;
        Mat23 Jp;
        valid_[k] = reprojection_jacobians(K_, cams_[static_cast<std::size_t>(o.cam)], pts_[static_cast<std::size_t>(o.point)],
                                           o.uv, r, Jc, Jp);
        if (!valid_[k]) continue;
        const double rn = r.norm();
        const double w = rn <= opt_.huber_px ? 1.0 : opt_.huber_px / rn;
        std::size_t j = static_cast<std::size_t>(o.point);
        V_[j].noalias() += w * Jp.transpose() * Jp;
        bp_[j].noalias() -= w * Jp.transpose() * r;
        int ci = var_[static_cast<std::size_t>(o.cam)];
        if (ci < 0) continue;
        U_[static_cast<std::size_t>(ci)].noalias() += w * Jc.transpose() * Jc;
        bc_[static_cast<std::size_t>(ci)].noalias() -= w * Jc.transpose() * r;
        W_[k].noalias() = w * Jc.transpose() * Jp;
      }
      pos_ = end;
      if (pos_ == nobs) {
        add_priors();
        begin_iteration();
      }
      return true;
    }
    case Phase::schur: {
      // Reduced camera system S dc = rhs (upper block triangle of S).
      if (pos_ == 0) {
        S.setZero();
        for (int c = 0; c < nv_; ++c) {
          Mat6 Ud = U_[static_cast<std::size_t>(c)];
          for (int d = 0; d < 6; ++d) Ud(d, d) += lambda_ * Ud(d, d) + 1e-9;
          S.block<6, 6>(6 * c, 6 * c) = Ud;
          rhs.segment<6>(6 * c) = bc_[static_cast<std::size_t>(c)];
        }
      }
      long work = 0;
      std::size_t j = pos_;
      for (; j < npt && work < kSchurBlocksPerChunk; ++j) {
        Mat3 Vd = V_[j];
        for (int d = 0; d < 3; ++d) Vd(d, d) += lambda_ * Vd(d, d) + 1e-12;
        Vinv_[j] = Vd.inverse();
        const int b0 = pstart_[j], b1 = pstart_[j + 1];
        work += static_cast<long>(b1 - b0) * (b1 - b0 + 1) / 2 + 1;
        for (int a = b0; a < b1; ++a) {
          std::size_t ka = static_cast<std::size_t>(pidx_[static_cast<std::size_t>(a)]);
          int ca = var_[static_cast<std::size_t>(obs_[ka].cam)];
          if (ca < 0 || !valid_[ka]) continue;
          Mat63 Y = W_[ka] * Vinv_[j];
          rhs.segment<6>(6 * ca).noalias() -= Y * bp_[j];
          for (int b = b0; b < b1; ++b) {
            std::size_t kb = static_cast<std::size_t>(pidx_[static_cast<std::size_t>(b)]);
            int cb = var_[static_cast<std::size_t>(obs_[kb].cam)];
            if (cb < ca || !valid_[kb]) continue;  // upper triangle only
            S.block<6, 6>(6 * ca, 6 * cb).noalias() -= Y * W_[kb].transpose();
          }
        }
      }
      pos_ = j;
      if (pos_ == npt) {
        phase_ = Phase::factor;
        pos_ = 0;
        factor_ok_ = true;
      }
      return true;
    }
    case Phase::factor: {
      // Right-looking block Cholesky S = U^T U, one 6-wide block row per chunk (in place, upper).
      if (pos_ < static_cast<std::size_t>(nv_)) {
        const Eigen::Index r = static_cast<Eigen::Index>(6 * pos_), m = n - r - 6;
        Eigen::LLT<Mat6, Eigen::Upper> llt(S.block<6, 6>(r, r));
        if (llt.info() != Eigen::Success) {
          factor_ok_ = false;
          pos_ = static_cast<std::size_t>(nv_);
        } else {
          const Mat6 Ukk = llt.matrixU();
          S.block<6, 6>(r, r) = Ukk;
          if (m > 0) {
            auto row = S.block(r, r + 6, 6, m);
            Ukk.transpose().triangularView<Eigen::Lower>().solveInPlace(row);
            S.block(r + 6, r + 6, m, m).selfadjointView<Eigen::Upper>().rankUpdate(row.transpose(), -1.0);
          }
          ++pos_;
        }
      }
      if (pos_ < static_cast<std::size_t>(nv_)) return true;
      pos_ = 0;
      if (!factor_ok_) {
        lambda_ *= 10;
        if (++it_ >= opt_.max_iterations) return false;
        begin_iteration();
        return true;
      }
      phase_ = Phase::solve;
      return true;
    }
    case Phase::solve: {
      dc = rhs;
      if (n > 0) {
        S.triangularView<Eigen::Upper>().transpose().solveInPlace(dc);
        S.triangularView<Eigen::Upper>().solveInPlace(dc);
      }
      for (std::size_t i = 0; i < cams_.size(); ++i) {
        cams_new_[i] = cams_[i];
        int c = var_[i];
        if (c < 0) continue;
        cams_new_[i] = perturbed(cams_[i], dc.segment<6>(6 * c));
      }
      phase_ = Phase::backsub;
      pos_ = 0;
      return true;
    }
    case Phase::backsub: {
      const std::size_t end = std::min(npt, pos_ + kPointChunk);
      for (std::size_t j = pos_; j < end; ++j) {
        Vec3 b = bp_[j];
        for (int a = pstart_[j]; a < pstart_[j + 1]; ++a) {
          std::size_t ka = static_cast<std::size_t>(pidx_[static_cast<std::size_t>(a)]);
          int ca = var_[static_cast<std::size_t>(obs_[ka].cam)];
          if (ca < 0 || !valid_[ka]) continue;
          b.noalias() -= W_[ka].transpose() * dc.segment<6>(6 * ca);
        }
        pts_new_[j] = pts_[j] + Vinv_[j] * b;
      }
      pos_ = end;
      if (pos_ == npt) {
        phase_ = Phase::cost_new;
        pos_ = 0;
      }
      return true;
    }
    case Phase::decide: {
      ++it_;
      if (new_n_ >= cost_n_ && new_robust_ < cost_robust_) {
        double gain = (cost_robust_ - new_robust_) / std::max(cost_robust_, 1e-300);
        std::copy(cams_new_.begin(), cams_new_.end(), cams_.begin());
        std::copy(pts_new_.begin(), pts_new_.end(), pts_.begin());
        cost_robust_ = new_robust_, cost_plain_ = new_plain_, cost_n_ = new_n_;
        rep_.prior_cost = new_prior_;
        lambda_ = std::max(lambda_ / 3, 1e-9);
        if (gain < opt_.rel_tolerance || it_ >= opt_.max_iterations) return false;
        phase_ = Phase::linearise;
        pos_ = 0;
        return true;
      }
      lambda_ *= 4;
      if (lambda_ > 1e8 || it_ >= opt_.max_iterations) return false;
      begin_iteration();
      return true;
    }
    case Phase::done:
      return false;
  }
  return false;
}

Result<BaReport> bundle_adjust(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs,
                               const Intrinsics& K, const BaOptions& opt, std::pmr::memory_resource* mr,
                               std::span<const BaPrior> priors) {
  BundleAdjuster ba(cams, points, obs, K, opt, mr, priors);
  ba.step(Budget::unlimited());
  return ba.report();
}

}  // namespace magpie::model
