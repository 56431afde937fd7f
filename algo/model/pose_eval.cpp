#include "algo/model/pose_eval.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace magpie::model {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

Result<PoseEval> evaluate_poses(const std::vector<Mat3>& est_R, const std::vector<Vec3>& est_t,
                                const std::vector<Mat3>& true_R, const std::vector<Vec3>& true_t,
                                const std::vector<bool>& use) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < use.size() && i < true_R.size() && i < est_R.size(); ++i)
    if (use[i]) idx.push_back(i);
  if (idx.size() < 3) return Error::make(Err::too_few_views, "pose evaluation needs 3 views, got %zu", idx.size());
  Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(idx.size())), dst(3, static_cast<Eigen::Index>(idx.size()));
  for (std::size_t k = 0; k < idx.size(); ++k) {
    std::size_t i = idx[k];
    src.col(static_cast<Eigen::Index>(k)) = -est_R[i].transpose() * est_t[i];
    dst.col(static_cast<Eigen::Index>(k)) = -true_R[i].transpose() * true_t[i];
  }
  Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
  Mat3 sQ = T.topLeftCorner<3, 3>();
  double s = std::cbrt(sQ.determinant());
  Mat3 Q = sQ / s;
  Vec3 trans = T.topRightCorner<3, 1>();

  PoseEval ev;
  ev.views = static_cast<int>(idx.size());
  ev.scale = s;
  Vec3 centroid = dst.rowwise().mean();
  double r = 0;
  for (Eigen::Index k = 0; k < dst.cols(); ++k) r += (dst.col(k) - centroid).norm();
  ev.radius = r / static_cast<double>(dst.cols());
  std::vector<double> rot, cen;
  for (std::size_t k = 0; k < idx.size(); ++k) {
    std::size_t i = idx[k];
    Mat3 Ra = est_R[i] * Q.transpose();  // estimated camera rotation in the true world frame
    Eigen::AngleAxisd d(true_R[i] * Ra.transpose());
    rot.push_back(rad2deg(std::abs(d.angle())));
    Vec3 c = s * Q * src.col(static_cast<Eigen::Index>(k)) + trans;
    cen.push_back(100.0 * (c - dst.col(static_cast<Eigen::Index>(k))).norm() / ev.radius);
  }
  ev.median_rot_deg = median(rot);
  ev.max_rot_deg = *std::max_element(rot.begin(), rot.end());
  ev.median_centre_pct = median(cen);
  ev.max_centre_pct = *std::max_element(cen.begin(), cen.end());
  return ev;
}

}  // namespace magpie::model
