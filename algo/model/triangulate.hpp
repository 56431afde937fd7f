// Small multi-view geometry helpers shared by SfM and the dense stage.
#pragma once
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "algo/core/geometry.hpp"
#include "algo/model/bundle_adjust.hpp"

namespace magpie::model {

// Normalised viewing ray (z = 1) of a pixel.
inline Vec3 pixel_ray(const Intrinsics& K, double x, double y) { return Vec3((x - K.cx) / K.fx, (y - K.cy) / K.fy, 1.0); }

inline Vec3 camera_centre(const BaCamera& c) { return -c.R.transpose() * c.t; }

inline double angle_between_deg(const Vec3& a, const Vec3& b) {
  double c = a.normalized().dot(b.normalized());
  return rad2deg(std::acos(std::clamp(c, -1.0, 1.0)));
}

// Linear (DLT) triangulation of n normalised rays seen from poses x_cam = R X + t.
// Fixed-size normal equations: no heap.
inline bool triangulate_dlt(const Vec3* rays, const BaCamera* const* cams, int n, Vec3& X) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = cams[i]->R;
    P.col(3) = cams[i]->t;
    Eigen::RowVector4d r1 = rays[i].x() * P.row(2) - P.row(0);
    Eigen::RowVector4d r2 = rays[i].y() * P.row(2) - P.row(1);
    A.noalias() += r1.transpose() * r1 + r2.transpose() * r2;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(A);
  Eigen::Vector4d h = es.eigenvectors().col(0);
  if (std::abs(h(3)) < 1e-12) return false;
  X = h.head<3>() / h(3);
  return true;
}

}  // namespace magpie::model
