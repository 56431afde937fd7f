#include "algo/model/desk_segment.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/Eigenvalues>
#include <random>

namespace magpie::model {

DeskSegmentStats segment_on_desk(std::pmr::vector<pc::OrientedPoint>& pts, const Vec3& object, const DeskSegmentParams& p) {
  DeskSegmentStats st;
  auto pos = [](const pc::OrientedPoint& q) { return Vec3(q.x, q.y, q.z); };
  // The fit sees an even sample of the points near the object (its cost is bounded by it).
  std::vector<Vec3> near;
  for (const auto& q : pts)
    if ((pos(q) - object).norm() < p.fit_radius) near.push_back(pos(q));
  std::vector<Vec3> sample;
  const std::size_t stride = std::max<std::size_t>(1, near.size() / static_cast<std::size_t>(std::max(1, p.sample)));
  for (std::size_t i = 0; i < near.size(); i += stride) sample.push_back(near[i]);
  std::mt19937 rng(p.seed);
  Vec3 best_n = Vec3::UnitZ();
  double best_d = 0;
  long best = 0;
  if (sample.size() >= 3) {
    std::uniform_int_distribution<std::size_t> pick(0, sample.size() - 1);
    for (int it = 0; it < p.iterations; ++it) {
      const Vec3 &a = sample[pick(rng)], &b = sample[pick(rng)], &c = sample[pick(rng)];
      Vec3 n = (b - a).cross(c - a);
      if (n.norm() < 1e-9) continue;
      n.normalize();
      // Orient the plane towards the object (the object stands on the desk, so its position is
      // on the desk's upper side); with up known, that side must also be up: a face of the
      // object above its centre (a box top) is no desk.
      if (n.dot(object - a) < 0) n = -n;
      const double d = -n.dot(a);
      if (n.dot(object) + d < p.min_object_height) continue;
      if (p.up.norm() > 0 && n.dot(p.up.normalized()) < std::cos(p.max_tilt_deg * M_PI / 180)) continue;
      long count = 0, below = 0;
      for (const Vec3& x : sample) {
        const double h = n.dot(x) + d;
        count += std::abs(h) < p.plane_tol;
        below += h < -p.below_margin;
      }
      if (static_cast<double>(below) > p.max_below * static_cast<double>(count)) continue;
      if (count > best) best = count, best_n = n, best_d = d;
    }
  }
  const bool found = sample.size() >= 3 && best >= p.min_inlier_fraction * static_cast<double>(sample.size());
  if (found) {
    // Least-squares refit on the inliers (centroid + smallest principal axis).
    Vec3 mean = Vec3::Zero();
    long n = 0;
    for (const Vec3& x : sample)
      if (std::abs(best_n.dot(x) + best_d) < p.plane_tol) mean += x, ++n;
    mean /= static_cast<double>(std::max(1L, n));
    Mat3 C = Mat3::Zero();
    for (const Vec3& x : sample)
      if (std::abs(best_n.dot(x) + best_d) < p.plane_tol) C += (x - mean) * (x - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    Vec3 nn = es.eigenvectors().col(0).normalized();
    if (nn.dot(best_n) < 0) nn = -nn;
    best_n = nn;
    best_d = -nn.dot(mean);
    // The object's side, as in the hypotheses: where its position is.
    if (best_n.dot(object) + best_d < 0) best_n = -best_n, best_d = -best_d;
    st.plane_found = true;
    st.normal = best_n;
    st.offset = best_d;
    st.plane_inliers = best;
  }
  const Vec3 foot_obj = object - (best_n.dot(object) + best_d) * best_n;
  auto off = [&](const pc::OrientedPoint& q) {
    const Vec3 x = pos(q);
    if (!found) return (x - object).norm() > p.radius;
    const double h = best_n.dot(x) + best_d;
    if (h < p.above_margin || h > p.max_height) return true;
    return ((x - h * best_n) - foot_obj).norm() > p.radius;
  };
  const std::size_t before = pts.size();
  pts.erase(std::remove_if(pts.begin(), pts.end(), off), pts.end());
  st.kept = static_cast<long>(pts.size());
  st.removed = static_cast<long>(before - pts.size());
  return st;
}

}  // namespace magpie::model
