// Bundle adjustment: Levenberg-Marquardt over camera poses (R, t with x_cam = R X + t) and 3D
// points, minimising Huber-robust pixel reprojection error. The normal equations are reduced to
// the cameras by the Schur complement (points are eliminated block by block), so the dense solve
// is 6 x cameras wide; all buffers come from the given memory resource.
#pragma once
#include <memory_resource>
#include <span>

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
};

// Projects X through camera c; false when behind the camera.
inline bool project(const Intrinsics& K, const Mat3& R, const Vec3& t, const Vec3& X, Vec2& uv) {
  Vec3 p = R * X + t;
  if (p.z() <= 1e-9) return false;
  uv = Vec2(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
  return true;
}

Result<BaReport> bundle_adjust(std::span<BaCamera> cams, std::span<Vec3> points, std::span<const BaObs> obs,
                               const Intrinsics& K, const BaOptions& opt, std::pmr::memory_resource* mr);

}  // namespace magpie::model
