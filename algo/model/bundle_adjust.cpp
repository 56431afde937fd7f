#include "algo/model/bundle_adjust.hpp"

#include <Eigen/Cholesky>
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

}  // namespace

Result<BaReport> bundle_adjust(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs,
                               const Intrinsics& K, const BaOptions& opt, std::pmr::memory_resource* mr) {
  BaReport rep;
  const std::size_t ncam = cams.size(), npt = points.size(), nobs = obs.size();
  // Variable camera index (-1 = fixed).
  std::pmr::vector<int> var(ncam, -1, mr);
  int nv = 0;
  for (std::size_t i = 0; i < ncam; ++i)
    if (!cams[i].fixed) var[i] = nv++;
  rep.cameras_free = nv;
  rep.observations = static_cast<int>(nobs);
  // Observations grouped by point (CSR).
  std::pmr::vector<int> pstart(npt + 1, 0, mr), pidx(nobs, 0, mr);
  for (const BaObs& o : obs) ++pstart[static_cast<std::size_t>(o.point) + 1];
  for (std::size_t j = 0; j < npt; ++j) pstart[j + 1] += pstart[j];
  {
    std::pmr::vector<int> fill(pstart.begin(), pstart.end() - 1, mr);
    for (std::size_t k = 0; k < nobs; ++k) pidx[static_cast<std::size_t>(fill[static_cast<std::size_t>(obs[k].point)]++)] = static_cast<int>(k);
  }

  // Linearisation buffers.
  std::pmr::vector<Mat6> U(static_cast<std::size_t>(nv), mr);
  std::pmr::vector<Vec6> bc(static_cast<std::size_t>(nv), mr);
  std::pmr::vector<Mat3> V(npt, mr);
  std::pmr::vector<Vec3> bp(npt, mr);
  std::pmr::vector<Mat63> W(nobs, mr);
  std::pmr::vector<std::uint8_t> valid(nobs, 0, mr);
  const std::size_t n = static_cast<std::size_t>(6 * nv);
  std::pmr::vector<double> sbuf(n * n, mr), rbuf(n, mr);
  std::pmr::vector<Mat3> Vinv(npt, mr);
  std::pmr::vector<Vec3> dp(npt, mr);
  std::pmr::vector<BaCamera> cams_new(cams.begin(), cams.end(), mr);
  std::pmr::vector<Vec3> pts_new(points.begin(), points.end(), mr);

  auto linearise = [&]() {
    for (auto& u : U) u.setZero();
    for (auto& b : bc) b.setZero();
    for (auto& v : V) v.setZero();
    for (auto& b : bp) b.setZero();
    for (std::size_t k = 0; k < nobs; ++k) {
      const BaObs& o = obs[k];
      const BaCamera& cam = cams[static_cast<std::size_t>(o.cam)];
      const Vec3& X = points[static_cast<std::size_t>(o.point)];
      Vec3 RX = cam.R * X;
      Vec3 p = RX + cam.t;
      valid[k] = p.z() > 1e-9;
      if (!valid[k]) continue;
      double iz = 1.0 / p.z();
      Vec2 r(K.fx * p.x() * iz + K.cx - o.uv.x(), K.fy * p.y() * iz + K.cy - o.uv.y());
      double rn = r.norm();
      double w = rn <= opt.huber_px ? 1.0 : opt.huber_px / rn;
      Mat23 Jproj;
      Jproj << K.fx * iz, 0, -K.fx * p.x() * iz * iz, 0, K.fy * iz, -K.fy * p.y() * iz * iz;
      Mat23 Jp = Jproj * cam.R;
      std::size_t j = static_cast<std::size_t>(o.point);
      V[j].noalias() += w * Jp.transpose() * Jp;
      bp[j].noalias() -= w * Jp.transpose() * r;
      int ci = var[static_cast<std::size_t>(o.cam)];
      if (ci < 0) continue;
      Mat26 Jc;
      Jc.leftCols<3>() = -Jproj * skew(RX);
      Jc.rightCols<3>() = Jproj;
      U[static_cast<std::size_t>(ci)].noalias() += w * Jc.transpose() * Jc;
      bc[static_cast<std::size_t>(ci)].noalias() -= w * Jc.transpose() * r;
      W[k].noalias() = w * Jc.transpose() * Jp;
    }
  };

  Cost cost = evaluate(cams, points, obs, K, opt.huber_px);
  rep.rms_before = cost.n ? std::sqrt(cost.plain / cost.n) : 0;
  double lambda = 1e-4;
  linearise();
  int it = 0;
  for (; it < opt.max_iterations; ++it) {
    // Reduced camera system S dc = r.
    Eigen::Map<Eigen::MatrixXd> S(sbuf.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
    Eigen::Map<Eigen::VectorXd> rhs(rbuf.data(), static_cast<Eigen::Index>(n));
    S.setZero();
    for (int c = 0; c < nv; ++c) {
      Mat6 Ud = U[static_cast<std::size_t>(c)];
      for (int d = 0; d < 6; ++d) Ud(d, d) += lambda * Ud(d, d) + 1e-9;
      S.block<6, 6>(6 * c, 6 * c) = Ud;
      rhs.segment<6>(6 * c) = bc[static_cast<std::size_t>(c)];
    }
    for (std::size_t j = 0; j < npt; ++j) {
      Mat3 Vd = V[j];
      for (int d = 0; d < 3; ++d) Vd(d, d) += lambda * Vd(d, d) + 1e-12;
      Vinv[j] = Vd.inverse();
      for (int a = pstart[j]; a < pstart[j + 1]; ++a) {
        std::size_t ka = static_cast<std::size_t>(pidx[static_cast<std::size_t>(a)]);
        int ca = var[static_cast<std::size_t>(obs[ka].cam)];
        if (ca < 0 || !valid[ka]) continue;
        Mat63 Y = W[ka] * Vinv[j];
        rhs.segment<6>(6 * ca).noalias() -= Y * bp[j];
        for (int b = pstart[j]; b < pstart[j + 1]; ++b) {
          std::size_t kb = static_cast<std::size_t>(pidx[static_cast<std::size_t>(b)]);
          int cb = var[static_cast<std::size_t>(obs[kb].cam)];
          if (cb < ca || !valid[kb]) continue;  // upper triangle only
          S.block<6, 6>(6 * ca, 6 * cb).noalias() -= Y * W[kb].transpose();
        }
      }
    }
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Upper> llt(S);
    if (llt.info() != Eigen::Success) {
      lambda *= 10;
      continue;
    }
    Eigen::VectorXd dc = n ? Eigen::VectorXd(llt.solve(rhs)) : Eigen::VectorXd();
    // Back-substitute the points and apply the step to copies.
    for (std::size_t j = 0; j < npt; ++j) {
      Vec3 b = bp[j];
      for (int a = pstart[j]; a < pstart[j + 1]; ++a) {
        std::size_t ka = static_cast<std::size_t>(pidx[static_cast<std::size_t>(a)]);
        int ca = var[static_cast<std::size_t>(obs[ka].cam)];
        if (ca < 0 || !valid[ka]) continue;
        b.noalias() -= W[ka].transpose() * dc.segment<6>(6 * ca);
      }
      dp[j] = Vinv[j] * b;
      pts_new[j] = points[j] + dp[j];
    }
    for (std::size_t i = 0; i < ncam; ++i) {
      cams_new[i] = cams[i];
      int c = var[i];
      if (c < 0) continue;
      Vec3 w = dc.segment<3>(6 * c);
      double ang = w.norm();
      Mat3 dR = ang > 1e-15 ? Mat3(Eigen::AngleAxisd(ang, w / ang)) : Mat3::Identity();
      cams_new[i].R = dR * cams[i].R;
      cams_new[i].t = cams[i].t + dc.segment<3>(6 * c + 3);
    }
    Cost nc = evaluate(cams_new, pts_new, obs, K, opt.huber_px);
    if (nc.n >= cost.n && nc.robust < cost.robust) {
      double gain = (cost.robust - nc.robust) / std::max(cost.robust, 1e-300);
      std::copy(cams_new.begin(), cams_new.end(), cams.begin());
      std::copy(pts_new.begin(), pts_new.end(), points.begin());
      cost = nc;
      lambda = std::max(lambda / 3, 1e-9);
      if (gain < opt.rel_tolerance) {
        ++it;
        break;
      }
      linearise();
    } else {
      lambda *= 4;
      if (lambda > 1e8) break;
    }
  }
  rep.iterations = it;
  rep.rms_after = cost.n ? std::sqrt(cost.plain / cost.n) : 0;
  return rep;
}

}  // namespace magpie::model
