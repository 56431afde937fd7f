// Pose priors in the bundle adjustment (--poses prior): the arm's poses are soft metric
// constraints that hold the gauge. Synthetic, seeded scenes on the mission's one-sided arc
// (27 views over 100 degrees at 0.3 m, VGA), where a free gauge plus a similarity fit let the
// structure drift: exact priors must stay put, noisy ones must be pulled towards the truth.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <memory_resource>
#include <random>
#include <vector>

#include "algo/capture/capture_plan.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/sfm.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

const Intrinsics kVga{525.0, 525.0, 319.5, 239.5};

// World -> camera rotation of a camera at c looking at target (the capture plan's convention).
Mat3 look_at(const Vec3& c, const Vec3& target) { return capture::look_at(c, target).linear().transpose(); }

Vec3 centre(const Mat3& R, const Vec3& t) { return -R.transpose() * t; }

double rot_deg(const Mat3& A, const Mat3& B) { return rad2deg(Eigen::AngleAxisd(Mat3(A * B.transpose())).angle()); }

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// A 6 x 6 x 10 cm textured box on the desk seen from the arc; each surface point is one track,
// observed (0.3 px noise) in every view that faces its side and sees it inside the image.
struct Scene {
  std::vector<Mat3> R;
  std::vector<Vec3> t;
  std::vector<Vec3> X;  // per track
  Tracks tracks;
};

Scene make_scene(std::uint32_t seed) {
  Scene s;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.03, 0.03), h(0.0, 0.1);
  std::normal_distribution<double> px(0, 0.3);
  const int views = 27;
  const Vec3 target(0, 0, 0.05);
  for (int i = 0; i < views; ++i) {
    const double a = deg2rad(-50.0 + 100.0 * i / (views - 1)), el = deg2rad(35);
    const Vec3 c = target + 0.3 * Vec3(std::cos(el) * std::cos(a), std::cos(el) * std::sin(a), std::sin(el));
    s.R.push_back(look_at(c, target));
    s.t.push_back(-s.R.back() * c);
  }
  s.tracks.start.push_back(0);
  for (int j = 0; j < 1500; ++j) {
    Vec3 X, n;
    switch (j % 4) {  // the top and the three sides the arc can see
      case 0: X = Vec3(u(rng), u(rng), 0.1), n = Vec3(0, 0, 1); break;
      case 1: X = Vec3(0.03, u(rng), h(rng)), n = Vec3(1, 0, 0); break;
      case 2: X = Vec3(u(rng), 0.03, h(rng)), n = Vec3(0, 1, 0); break;
      default: X = Vec3(u(rng), -0.03, h(rng)), n = Vec3(0, -1, 0); break;
    }
    int seen = 0;
    for (int i = 0; i < views; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (n.dot(centre(s.R[k], s.t[k]) - X) < 0.02) continue;  // grazing or back-facing
      Vec2 uv;
      if (!project(kVga, s.R[k], s.t[k], X, uv) || uv.x() < 0 || uv.y() < 0 || uv.x() > 639 || uv.y() > 479) continue;
      s.tracks.obs.push_back({i, j, static_cast<float>(uv.x() + px(rng)), static_cast<float>(uv.y() + px(rng))});
      ++seen;
    }
    if (seen < 2) {
      s.tracks.obs.resize(static_cast<std::size_t>(s.tracks.start.back()));
      continue;
    }
    s.tracks.start.push_back(static_cast<std::int32_t>(s.tracks.obs.size()));
    s.X.push_back(X);
  }
  return s;
}

struct Errors {
  double centre_med_mm = 0, centre_max_mm = 0, rot_med_deg = 0, point_med_mm = 0;
  int registered = 0;
};

// `adjusted` (empty: all): the views in the bundle adjustments; the others are placed at the end.
// `only` (empty: all): the views whose pose errors are reported.
Errors run_prior(const Scene& s, const std::vector<Mat3>& R, const std::vector<Vec3>& t, const SfmParams& p,
                 const std::vector<bool>& adjusted = {}, const std::vector<bool>& only = {}) {
  const int views = static_cast<int>(s.R.size());
  Sfm sfm(s.tracks, views, kVga, p, std::pmr::get_default_resource());
  sfm.set_poses(R, t, std::vector<bool>(static_cast<std::size_t>(views), true), PoseMode::prior);
  if (!adjusted.empty()) sfm.set_adjusted(adjusted);
  StepState st = StepState::running;
  while (st == StepState::running) st = sfm.step(Budget::unlimited());
  REQUIRE(st == StepState::done);
  Errors e;
  std::vector<double> ce, re, pe;
  for (int f = 0; f < views; ++f) {
    if (!sfm.registered(f)) continue;
    ++e.registered;
    const std::size_t k = static_cast<std::size_t>(f);
    if (!only.empty() && !only[k]) continue;
    const BaCamera& c = sfm.camera(f);
    ce.push_back(1e3 * (centre(c.R, c.t) - centre(s.R[k], s.t[k])).norm());
    re.push_back(rot_deg(c.R, s.R[k]));
  }
  for (int tr = 0; tr < s.tracks.count(); ++tr)
    if (sfm.has_point(tr)) pe.push_back(1e3 * (sfm.point(tr) - s.X[static_cast<std::size_t>(tr)]).norm());
  REQUIRE(pe.size() > 1000);
  e.centre_med_mm = median(ce);
  e.centre_max_mm = *std::max_element(ce.begin(), ce.end());
  e.rot_med_deg = median(re);
  e.point_med_mm = median(pe);
  return e;
}

}  // namespace

TEST_CASE("pose priors alone pull free cameras onto them in a few Gauss-Newton steps", "[model]") {
  // No observations: only the prior residuals, so a right Jacobian converges quadratically.
  std::vector<BaCamera> cams;
  std::vector<BaPrior> priors;
  for (int i = 0; i < 5; ++i) {
    const Vec3 c(0.3 * std::cos(i), 0.3 * std::sin(i), 0.2);
    BaPrior p;
    p.R = look_at(c, Vec3::Zero());
    p.centre = c;
    p.centre_w = 0.3 / 0.002;
    p.rot_w = 0.3 / deg2rad(0.3);
    priors.push_back(p);
    BaCamera cam;
    cam.R = Mat3(Eigen::AngleAxisd(deg2rad(2.0), Vec3(1, -2, 0.5).normalized())) * p.R;
    cam.t = -cam.R * (c + Vec3(0.01, -0.02, 0.015));
    cams.push_back(cam);
  }
  std::vector<Vec3> pts;
  std::vector<BaObs> obs;
  BaOptions opt;
  opt.max_iterations = 6;
  opt.rel_tolerance = 1e-12;
  auto rep = bundle_adjust(cams, pts, obs, kVga, opt, std::pmr::get_default_resource(), priors);
  REQUIRE(rep.ok());
  INFO("iterations " << rep->iterations << ", prior cost " << rep->prior_cost);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    CHECK((centre(cams[i].R, cams[i].t) - priors[i].centre).norm() < 1e-7);
    CHECK(rot_deg(cams[i].R, priors[i].R) < 1e-5);
  }
}

TEST_CASE("exact pose priors stay put through the refinement of a one-sided arc", "[model]") {
  const Scene s = make_scene(11);
  const Errors e = run_prior(s, s.R, s.t, SfmParams{});
  INFO("registered " << e.registered << ", centre median " << e.centre_med_mm << " max " << e.centre_max_mm
                     << " mm, rotation median " << e.rot_med_deg << " deg, points median " << e.point_med_mm << " mm");
  // Measured 0.11 / 0.34 mm, 0.029 deg, points 0.17 mm; the free gauge with the similarity
  // fit gave 0.10 / 0.32 mm, 0.074 deg, points 0.37 mm.
  CHECK(e.registered == 27);
  CHECK(e.centre_med_mm < 0.2);
  CHECK(e.centre_max_mm < 0.6);
  CHECK(e.rot_med_deg < 0.05);
  CHECK(e.point_med_mm < 0.25);
}

namespace {

// The arm's pose of every view, off by N(0, 2 mm) per axis and N(0, 0.3 deg) about x and y,
// and the errors of those priors.
struct NoisyPriors {
  std::vector<Mat3> R;
  std::vector<Vec3> t;
  double centre_med_mm = 0, rot_med_deg = 0;
};

NoisyPriors noisy_priors(const Scene& s) {
  std::mt19937 rng(5);
  std::normal_distribution<double> mm(0, 0.002), deg(0, deg2rad(0.3));
  NoisyPriors n{s.R, s.t};
  std::vector<double> ce0, re0;
  for (std::size_t k = 0; k < n.R.size(); ++k) {
    const Vec3 c = centre(s.R[k], s.t[k]) + Vec3(mm(rng), mm(rng), mm(rng));
    n.R[k] = Mat3(Eigen::AngleAxisd(deg(rng), Vec3::UnitX())) * Mat3(Eigen::AngleAxisd(deg(rng), Vec3::UnitY())) * s.R[k];
    n.t[k] = -n.R[k] * c;
    ce0.push_back(1e3 * (c - centre(s.R[k], s.t[k])).norm());
    re0.push_back(rot_deg(n.R[k], s.R[k]));
  }
  n.centre_med_mm = median(ce0);
  n.rot_med_deg = median(re0);
  return n;
}

}  // namespace

TEST_CASE("noisy pose priors (2 mm, 0.3 deg) are pulled towards the truth", "[model]") {
  const Scene s = make_scene(12);
  const NoisyPriors n = noisy_priors(s);
  const Errors e = run_prior(s, n.R, n.t, SfmParams{});
  INFO("priors: centre median " << n.centre_med_mm << " mm, rotation median " << n.rot_med_deg << " deg; refined: centre median "
                                << e.centre_med_mm << " max " << e.centre_max_mm << " mm, rotation median "
                                << e.rot_med_deg << " deg, points median " << e.point_med_mm << " mm");
  // Measured: priors 2.55 mm / 0.33 deg -> 0.45 mm / 0.105 deg, points 0.24 mm; the free gauge
  // with the similarity fit gave 0.51 mm / 0.49 deg (worse than the priors), points 2.2 mm.
  CHECK(e.registered == 27);
  CHECK(e.centre_med_mm < 0.5 * n.centre_med_mm);
  CHECK(e.rot_med_deg < 0.5 * n.rot_med_deg);
  CHECK(e.point_med_mm < 0.5);
}

TEST_CASE("views left out of the adjustment are placed on its points with their noisy priors", "[model]") {
  // A long stream adjusts every 3rd view only (its kept frames); the others are placed at the
  // end by a pose-only refinement with their priors, and must come out as well as if adjusted.
  const Scene s = make_scene(12);
  const NoisyPriors n = noisy_priors(s);
  std::vector<bool> adjusted(n.R.size()), left_out(n.R.size());
  for (std::size_t k = 0; k < n.R.size(); ++k) adjusted[k] = k % 3 == 0, left_out[k] = !adjusted[k];
  const Errors all = run_prior(s, n.R, n.t, SfmParams{}, {}, left_out);
  const Errors e = run_prior(s, n.R, n.t, SfmParams{}, adjusted, left_out);
  INFO("left-out views: priors centre median " << n.centre_med_mm << " mm, rotation " << n.rot_med_deg << " deg; all adjusted "
                                              << all.centre_med_mm << " mm " << all.rot_med_deg << " deg; placed "
                                              << e.centre_med_mm << " mm " << e.rot_med_deg << " deg; points median "
                                              << e.point_med_mm << " mm");
  CHECK(e.registered == 27);
  CHECK(e.rot_med_deg < 0.5 * n.rot_med_deg);
  // Measured: all adjusted 0.46 mm / 0.11 deg, points 0.24 mm; a third adjusted and the rest
  // placed 0.98 mm / 0.12 deg, points 1.03 mm: here only nine priors hold the gauge, so the
  // whole model sits off by their mean error (2.5 mm / 3); a stream of 134 adjusts 45.
  CHECK(e.centre_med_mm < 0.5 * n.centre_med_mm);
  CHECK(e.point_med_mm < 1.5);
}
