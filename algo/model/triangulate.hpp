// Small multi-view geometry helpers shared by SfM and the dense stage.
#pragma once
#include <Eigen/Cholesky>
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
// The DLT's normal matrix A (h^T A h: the squared algebraic error of X = h[0:3] / h[3]).
inline Eigen::Matrix4d dlt_normal_matrix(const Vec3* rays, const BaCamera* const* cams, int n) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = cams[i]->R;
    P.col(3) = cams[i]->t;
    Eigen::RowVector4d r1 = rays[i].x() * P.row(2) - P.row(0);
    Eigen::RowVector4d r2 = rays[i].y() * P.row(2) - P.row(1);
    A.noalias() += r1.transpose() * r1 + r2.transpose() * r2;
  }
  return A;
}

inline bool triangulate_dlt(const Vec3* rays, const BaCamera* const* cams, int n, Vec3& X) {
  const Eigen::Matrix4d A = dlt_normal_matrix(rays, cams, n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(A);
  Eigen::Vector4d h = es.eigenvectors().col(0);
  if (std::abs(h(3)) < 1e-12) return false;
  X = h.head<3>() / h(3);
  return true;
}

// The same DLT point for two rays without the 4x4 eigen-solver (the dense stage triangulates
// every accepted pixel): the inhomogeneous least-squares point (h = [X; 1]), then one step of
// inverse iteration on the normal matrix towards its smallest eigenvector, the DLT solution
// (a second step changes no dense decision on the soup can; the eigen-solver is the less
// precise of the two on this ill-conditioned matrix: 21 of 59870 soup points flip at the plane
// test). Rays that leave the system singular fall back to triangulate_dlt.
inline bool triangulate_two(const Vec3* rays, const BaCamera* const* cams, Vec3& X) {
  const Eigen::Matrix4d A = dlt_normal_matrix(rays, cams, 2);
  const Eigen::LDLT<Eigen::Matrix3d> l3(A.topLeftCorner<3, 3>());
  if (l3.info() != Eigen::Success || !l3.isPositive()) return triangulate_dlt(rays, cams, 2, X);
  Eigen::Vector4d h;
  h.head<3>() = l3.solve(-A.topRightCorner<3, 1>());
  h(3) = 1;
  const Eigen::Vector4d y = A.ldlt().solve(h);
  if (!y.allFinite() || std::abs(y(3)) < 1e-12 * y.norm()) return triangulate_dlt(rays, cams, 2, X);
  X = y.head<3>() / y(3);
  return X.allFinite() || triangulate_dlt(rays, cams, 2, X);
}

}  // namespace magpie::model
