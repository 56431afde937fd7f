// Two-camera scenes for the dense-pair tests: cameras 0.3 m out aimed at the origin as the
// capture plan aims them, corners projected into both views (the tracks a pair would share),
// and one densify_pair run over them.
#pragma once
#include <catch2/catch.hpp>

#include <memory_resource>
#include <vector>

#include "algo/model/dense.hpp"
#include "algo/model/triangulate.hpp"

namespace magpie::model::dense_scene {

inline const Intrinsics kSceneK{615.0, 615.0, 319.5, 239.5};

// Camera at `eye` looking at the origin (world z up, image y down).
inline BaCamera camera_at(const Vec3& eye) {
  const Vec3 z = (-eye).normalized();
  const Vec3 x = z.cross(Vec3::UnitZ()).normalized();
  const Vec3 y = z.cross(x);
  BaCamera c;
  c.R.row(0) = x.transpose();
  c.R.row(1) = y.transpose();
  c.R.row(2) = z.transpose();
  c.t = -c.R * eye;
  return c;
}

// X as a corner tracked in both views, when it projects into both.
inline void add_corner(DensePairInput& in, const Vec3& X) {
  Vec2 qa, qb;
  if (!project(kSceneK, in.ca.R, in.ca.t, X, qa) || !project(kSceneK, in.cb.R, in.cb.t, X, qb)) return;
  in.pa.emplace_back(static_cast<float>(qa.x()), static_cast<float>(qa.y()));
  in.pb.emplace_back(static_cast<float>(qb.x()), static_cast<float>(qb.y()));
  in.X.push_back(X);
}

struct DenseRun {
  DenseStats st;
  std::vector<pc::OrientedPoint> pts;
};

inline DenseRun run_dense_pair(const DensePairInput& in, const DenseParams& p) {
  std::pmr::vector<pc::OrientedPoint> out;
  out.reserve(100000);
  DenseRun r;
  REQUIRE(densify_pair(in, kSceneK, p, out, r.st).ok());
  r.pts.assign(out.begin(), out.end());
  return r;
}

}  // namespace magpie::model::dense_scene
