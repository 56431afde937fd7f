// Modeling (issue 4): unit tests on synthetic geometry, and the pipeline on a consecutive arc of
// the real templeRing images (12 views, ~7.6 degrees apart) against the Middlebury ground truth.
// The full 47-view and 16-view runs are in tools/bench/bench_model.cpp.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <random>

#include "algo/model/bundle_adjust.hpp"
#include "algo/model/desk_segment.hpp"
#include "algo/model/triangulate.hpp"
#include "algo/model/model_job.hpp"
#include "algo/model/model_output.hpp"
#include "algo/model/par_file.hpp"
#include "algo/model/pose_eval.hpp"
#include "algo/pointcloud/ply_io.hpp"
#include "firmware/cli.hpp"
#include "tests/support/test_data.hpp"

using namespace magpie;
using namespace magpie::model;

namespace {

Mat3 look_at(const Vec3& c, const Vec3& target) {
  Vec3 z = (target - c).normalized();
  Vec3 x = z.cross(Vec3(0, 0, 1)).normalized();
  Vec3 y = z.cross(x);
  Mat3 R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

const Intrinsics kK{1520.4, 1525.9, 302.32, 246.87};

struct Arc {
  std::vector<ViewPose> views;
  std::vector<std::string> names;
};

// Frames 13..24 of templeRing follow each other around the ring (the file order elsewhere jumps).
Arc temple_arc() {
  Arc a;
  auto v = read_par(test::data_path("middlebury/templeRing/templeR_par.txt"));
  REQUIRE(v.ok());
  for (int i = 12; i < 24; ++i) {
    a.views.push_back((*v)[static_cast<std::size_t>(i)]);
    a.names.push_back((*v)[static_cast<std::size_t>(i)].name);
  }
  return a;
}

// The job's registered poses against the truth, after the similarity alignment.
Result<PoseEval> evaluate_job(const ModelJob& job, const std::vector<ViewPose>& truth) {
  std::vector<Mat3> eR, tR;
  std::vector<Vec3> et, tt;
  std::vector<bool> use;
  for (int f = 0; f < job.frames(); ++f) {
    use.push_back(job.registered(f));
    eR.push_back(job.camera(f).R);
    et.push_back(job.camera(f).t);
    tR.push_back(truth[static_cast<std::size_t>(f)].R);
    tt.push_back(truth[static_cast<std::size_t>(f)].t);
  }
  return evaluate_poses(eR, et, tR, tt, use);
}

}  // namespace

TEST_CASE("par file round trip keeps K, R, t", "[model]") {
  std::string dir = test::temp_dir("model_par");
  ViewPose v;
  v.name = "a.png";
  v.K << 1500, 0, 300, 0, 1501, 250, 0, 0, 1;
  v.R = Mat3(Eigen::AngleAxisd(0.3, Vec3(0.2, 1, 0.1).normalized()));
  v.t = Vec3(0.01, -0.02, 0.5);
  REQUIRE(write_par(dir + "/p.txt", {v, v}).ok());
  auto r = read_par(dir + "/p.txt");
  REQUIRE(r.ok());
  REQUIRE(r->size() == 2);
  CHECK(((*r)[1].R - v.R).norm() < 1e-12);
  CHECK(((*r)[1].t - v.t).norm() < 1e-10);
  CHECK((*r)[1].K(1, 1) == Approx(1501));
  std::ofstream(dir + "/bad.txt") << "3\nx.png 1 2 3\n";
  auto bad = read_par(dir + "/bad.txt");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == Err::corrupt_data);
}

TEST_CASE("bundle adjustment recovers a perturbed ring to the noise level", "[model]") {
  std::mt19937 rng(7);
  std::normal_distribution<double> px(0, 0.3), jit(0, 0.01);
  std::uniform_real_distribution<double> box(-0.05, 0.05);
  std::vector<BaCamera> truth, cams;
  for (int i = 0; i < 12; ++i) {
    double a = 2 * kPi * i / 12;
    Vec3 c(0.5 * std::cos(a), 0.5 * std::sin(a), 0.2);
    BaCamera cam;
    cam.R = look_at(c, Vec3::Zero());
    cam.t = -cam.R * c;
    cam.fixed = i == 0;
    truth.push_back(cam);
  }
  std::vector<Vec3> X, X0;
  std::vector<BaObs> obs;
  for (int j = 0; j < 400; ++j) X.emplace_back(box(rng), box(rng), box(rng));
  for (int j = 0; j < 400; ++j)
    for (int i = 0; i < 12; ++i) {
      Vec2 uv;
      if (!project(kK, truth[i].R, truth[i].t, X[j], uv)) continue;
      obs.push_back({i, j, uv + Vec2(px(rng), px(rng))});
    }
  obs.push_back({3, 5, Vec2(10, 10)});  // one gross outlier: Huber must shrug it off
  cams = truth;
  for (int i = 1; i < 12; ++i) {
    cams[i].R = Mat3(Eigen::AngleAxisd(0.01, Vec3(jit(rng), jit(rng), 1).normalized())) * cams[i].R;
    cams[i].t += Vec3(jit(rng), jit(rng), jit(rng));
  }
  for (const Vec3& p : X) X0.push_back(p + Vec3(jit(rng), jit(rng), jit(rng)));
  // Fix the scale gauge too: the truth's second camera translation is known in this test.
  cams[1] = truth[1];
  cams[1].fixed = true;
  BaOptions opt;
  opt.max_iterations = 50;
  auto rep = bundle_adjust(cams, X0, obs, kK, opt, std::pmr::get_default_resource());
  REQUIRE(rep.ok());
  INFO("rms " << rep->rms_before << " -> " << rep->rms_after << " px in " << rep->iterations << " iterations");
  CHECK(rep->rms_before > 5.0);
  double worst = 0;
  for (int i = 0; i < 12; ++i) worst = std::max(worst, Eigen::AngleAxisd(cams[i].R * truth[i].R.transpose()).angle());
  CHECK(rad2deg(worst) < 0.05);
  double perr = 0;
  for (int j = 0; j < 400; ++j) perr = std::max(perr, (X0[j] - X[j]).norm());
  CHECK(perr < 1e-3);
}

TEST_CASE("two-view triangulation without the eigen-solver gives the DLT point", "[model]") {
  // Pairs of cameras 0.3 m from points around the origin, 4-25 degrees apart (the dense
  // stage's parallax range); rays exact, then with 0.3 px of noise.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> px(0, 0.3 / 525.0);
  double worst_exact = 0, worst_noisy = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 X(0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng));
    const double a0 = 0.5 * u(rng), a1 = a0 + deg2rad(4 + 10.5 * (u(rng) + 1));
    BaCamera c[2];
    for (int i = 0; i < 2; ++i) {
      const double a = i == 0 ? a0 : a1;
      const Vec3 eye(0.3 * std::cos(a), 0.3 * std::sin(a), 0.1 * u(rng));
      const Vec3 z = (-eye).normalized(), x = z.cross(Vec3::UnitZ()).normalized(), y = z.cross(x);
      c[i].R.row(0) = x.transpose(), c[i].R.row(1) = y.transpose(), c[i].R.row(2) = z.transpose();
      c[i].t = -c[i].R * eye;
    }
    const BaCamera* cams[2] = {&c[0], &c[1]};
    for (int noisy = 0; noisy < 2; ++noisy) {
      Vec3 rays[2];
      for (int i = 0; i < 2; ++i) {
        const Vec3 p = c[i].R * X + c[i].t;
        rays[i] = Vec3(p.x() / p.z() + noisy * px(rng), p.y() / p.z() + noisy * px(rng), 1);
      }
      Vec3 Xd = Vec3::Zero(), Xt = Vec3::Zero();
      REQUIRE(triangulate_dlt(rays, cams, 2, Xd));
      REQUIRE(triangulate_two(rays, cams, Xt));
      if (noisy) worst_noisy = std::max(worst_noisy, (Xt - Xd).norm());
      else worst_exact = std::max(worst_exact, (Xt - X).norm());
    }
  }
  CHECK(worst_exact < 1e-9);   // the exact point
  CHECK(worst_noisy < 1e-6);   // the DLT's own answer (a micrometre), not another estimator's
}

TEST_CASE("pose evaluation is blind to a similarity and sees a rotation error", "[model]") {
  std::vector<Mat3> R, Re;
  std::vector<Vec3> t, te;
  Mat3 Q(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  double s = 3.0;
  Vec3 T(1, 2, 3);
  for (int i = 0; i < 8; ++i) {
    double a = 2 * kPi * i / 8;
    Vec3 c(0.5 * std::cos(a), 0.5 * std::sin(a), 0.1);
    Mat3 Ri = look_at(c, Vec3::Zero());
    R.push_back(Ri);
    t.push_back(-Ri * c);
    // Same cameras in a world x' = s Q x + T: R' = R Q^T, c' = s Q c + T.
    Mat3 Rp = Ri * Q.transpose();
    Vec3 cp = s * Q * c + T;
    Re.push_back(i == 3 ? Mat3(Eigen::AngleAxisd(deg2rad(1.0), Vec3::UnitZ())) * Rp : Rp);
    te.push_back(-Re.back() * cp);
  }
  auto ev = evaluate_poses(Re, te, R, t, std::vector<bool>(8, true));
  REQUIRE(ev.ok());
  CHECK(ev->median_rot_deg < 1e-6);
  CHECK(ev->max_rot_deg == Approx(1.0).epsilon(1e-3));
  CHECK(ev->median_centre_pct < 0.1);  // view 3's centre moved with its rotation, the rest did not
  CHECK(ev->radius == Approx(0.5).epsilon(1e-9));
}

TEST_CASE("an untextured object is rejected with no_texture and the measured cause", "[model]") {
  MemorySource src;
  std::vector<std::uint8_t> grey(640 * 480 * 3, 128);
  for (int i = 0; i < 6; ++i) src.add(*frame_from_rgb(grey.data(), 640, 480));
  std::vector<std::uint8_t> buf(8u << 20);
  Arena arena("modeling", buf.data(), buf.size());
  ModelConfig cfg;
  cfg.K = kK;
  ModelJob job(src, arena, cfg);
  REQUIRE(job.step(Budget::unlimited()) == StepState::failed);
  CHECK(job.error().code == Err::no_texture);
  CHECK(std::string(job.error().text).find("features per frame") != std::string::npos);
}

TEST_CASE("a too small modeling arena is an error naming it, not a crash", "[model]") {
  MAGPIE_REQUIRE_DATA("middlebury/templeRing/templeR_par.txt");
  Arc arc = temple_arc();
  FolderSource src(test::data_path("middlebury/templeRing"), arc.names);
  std::vector<std::uint8_t> buf(256u << 10);
  Arena arena("modeling", buf.data(), buf.size());
  ModelConfig cfg;
  cfg.K = kK;
  ModelJob job(src, arena, cfg);
  REQUIRE(job.step(Budget::unlimited()) == StepState::failed);
  CHECK(job.error().code == Err::pool_exhausted);
  CHECK(std::string(job.error().text).find("modeling") != std::string::npos);
}

TEST_CASE("templeRing arc, poses from images alone: every view registered, accurate after similarity alignment",
          "[model][data]") {
  MAGPIE_REQUIRE_DATA("middlebury/templeRing/templeR_par.txt");
  cv::setRNGSeed(1);
  Arc arc = temple_arc();
  FolderSource src(test::data_path("middlebury/templeRing"), arc.names);
  std::vector<std::uint8_t> buf(64u << 20);
  Arena arena("modeling", buf.data(), buf.size());
  ModelConfig cfg;
  cfg.K = kK;
  cfg.tracker.sequential = false;
  cfg.wide_max_frames = 0;  // KLT corners + ORB with retrieval, as the 47-view ring runs (not the wide-baseline path)
  cfg.dense_enabled = false;
  ModelJob job(src, arena, cfg);
  // Resumable: many small slices (a fake clock that expires every unit) give the same result.
  std::uint64_t tick = 0;
  Budget b{[](const void* c) { return ++*static_cast<std::uint64_t*>(const_cast<void*>(c)); }, &tick, 0};
  StepState st = StepState::running;
  int slices = 0;
  while (st == StepState::running && slices < 100000) {
    b.deadline_us = tick + 1;
    st = job.step(b);
    ++slices;
  }
  INFO(job.error().text);
  REQUIRE(st == StepState::done);
  CHECK(slices > 30);
  auto ev = evaluate_job(job, arc.views);
  REQUIRE(ev.ok());
  INFO("registered " << job.summary().registered << "/12, median rot " << ev->median_rot_deg << " deg, centre "
                     << ev->median_centre_pct << " % radius, rms " << job.summary().rms_px << " px");
  CHECK(job.summary().registered == 12);
  CHECK(ev->median_rot_deg < 0.3);
  CHECK(ev->median_centre_pct < 1.0);  // a 84-degree arc constrains the similarity less than a ring
  CHECK(job.summary().rms_px < 0.8);
  CHECK(job.summary().arena_high_water < (64u << 20));
}

TEST_CASE("templeSparseRing, poses from images alone: 16 views ~22 degrees apart registered, accurate",
          "[model][data]") {
  MAGPIE_REQUIRE_DATA("middlebury/templeSparseRing/templeSR_par.txt");
  cv::setRNGSeed(1);
  auto views = read_par(test::data_path("middlebury/templeSparseRing/templeSR_par.txt"));
  REQUIRE(views.ok());
  std::vector<std::string> names;
  for (const ViewPose& v : *views) names.push_back(v.name);
  FolderSource src(test::data_path("middlebury/templeSparseRing"), names);
  std::vector<std::uint8_t> buf(64u << 20);
  Arena arena("modeling", buf.data(), buf.size());
  ModelConfig cfg;
  cfg.K = kK;
  cfg.tracker.sequential = false;  // 16 unordered views: the wide-baseline path (RootSIFT, every pair)
  cfg.dense_enabled = false;
  ModelJob job(src, arena, cfg);
  const StepState st = job.step(Budget::unlimited());
  INFO(job.error().text);
  REQUIRE(st == StepState::done);
  auto ev = evaluate_job(job, *views);
  REQUIRE(ev.ok());
  INFO("registered " << job.summary().registered << "/16, median rot " << ev->median_rot_deg << " deg, centre "
                     << ev->median_centre_pct << " % radius, rms " << job.summary().rms_px << " px");
  CHECK(job.summary().registered >= 14);  // the target (COLMAP here: 13)
  CHECK(ev->median_rot_deg < 0.35);       // target 0.5; measured 0.11
  CHECK(job.summary().arena_high_water < (64u << 20));
}

TEST_CASE("magpie model with known poses writes oriented, coloured points on the temple and its files",
          "[model][data]") {
  MAGPIE_REQUIRE_DATA("middlebury/templeRing/templeR_par.txt");
  Arc arc = temple_arc();
  std::string dir = test::temp_dir("model_cli");
  REQUIRE(write_par(dir + "/arc_par.txt", arc.views).ok());
  std::string images = test::data_path("middlebury/templeRing");
  std::string par = dir + "/arc_par.txt", out = dir + "/out";
  const char* argv[] = {"model", "--images", images.c_str(), "--par", par.c_str(), "--poses", "known", "--ordered",
                        "--out", out.c_str()};
  REQUIRE(cli::model_main(10, const_cast<char**>(argv)) == 0);
  REQUIRE(std::filesystem::exists(out + "/model.json"));
  auto poses = read_par(out + "/poses_par.txt");
  REQUIRE(poses.ok());
  CHECK(poses->size() == 12);
  auto cloud = pc::read_ply(out + "/model.ply");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->has_normals);
  REQUIRE(cloud->has_color);
  const auto& P = cloud->points;
  INFO(P.size() << " points");
  REQUIRE(P.size() > 20000);
  // The README's tight bounding box of the temple, grown by 5 mm for the base and noise.
  Vec3 lo(-0.023121 - 0.005, -0.038009 - 0.005, -0.091940 - 0.005), hi(0.078626 + 0.005, 0.121636 + 0.005, -0.017395 + 0.005);
  std::size_t inside = 0, facing = 0;
  for (const auto& p : P) {
    Vec3 x(p.x, p.y, p.z);
    if ((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all()) ++inside;
    // Normal points towards at least one camera of the arc.
    bool f = false;
    for (const auto& v : arc.views) f |= Vec3(p.nx, p.ny, p.nz).dot(v.centre() - x) > 0;
    facing += f;
  }
  CHECK(static_cast<double>(inside) / P.size() > 0.95);
  CHECK(facing == P.size());
}

TEST_CASE("desk segmentation keeps what stands on the fitted plane near the object", "[model]") {
  // A tilted desk (2 degrees, 1 mm noise) with a 6 cm cube on it at the object position, and a
  // second cube 0.3 m away; only the first cube is kept.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.001);
  std::uniform_real_distribution<double> u(-0.4, 0.4), c(-0.03, 0.03);
  const Mat3 tilt = Eigen::AngleAxisd(2 * M_PI / 180, Vec3::UnitX()).toRotationMatrix();
  const Vec3 desk(0.5, 0.2, 0.7), object = desk + tilt * Vec3(0, 0, 0.03);
  std::pmr::vector<pc::OrientedPoint> pts;
  auto add = [&](const Vec3& local, bool on_object) {
    Vec3 x = desk + tilt * (local + Vec3(0, 0, noise(rng)));
    pc::OrientedPoint q{};
    q.x = static_cast<float>(x.x()), q.y = static_cast<float>(x.y()), q.z = static_cast<float>(x.z());
    q.r = on_object ? 255 : 0;
    pts.push_back(q);
  };
  for (int i = 0; i < 20000; ++i) add(Vec3(u(rng), u(rng), 0), false);
  int on = 0;
  for (int i = 0; i < 3000; ++i, ++on) add(Vec3(c(rng), c(rng), 0.03 + c(rng)), true);
  for (int i = 0; i < 3000; ++i) add(Vec3(0.3 + c(rng), c(rng), 0.03 + c(rng)), false);
  DeskSegmentParams p;
  p.radius = 0.08;
  DeskSegmentStats st = segment_on_desk(pts, object, p);
  REQUIRE(st.plane_found);
  CHECK(angle_between_deg(st.normal, tilt * Vec3::UnitZ()) < 0.5);
  long kept_on = 0;
  for (const auto& q : pts) kept_on += q.r == 255;
  INFO("kept " << st.kept << ", on the object " << kept_on << " of " << on);
  CHECK(kept_on >= 0.85 * on);                       // the cube's bottom 4 mm band goes with the desk
  CHECK(st.kept - kept_on <= 0.01 * st.kept + 20);   // almost nothing else
}

TEST_CASE("tracks: chains joined by matches, a frame seen twice in a track dropped, built a feature at a time", "[model]") {
  // Frame 0 chains {0, 1, 2}, frame 1 {0, 1, 3} (KLT carried 0 and 1), frame 2 {4, 5}.
  std::vector<FrameFeatures> frames(3);
  const std::vector<std::vector<std::int32_t>> chains{{0, 1, 2}, {0, 1, 3}, {4, 5}};
  for (std::size_t f = 0; f < 3; ++f)
    for (std::size_t i = 0; i < chains[f].size(); ++i) {
      frames[f].px.emplace_back(static_cast<float>(10 * f + i), static_cast<float>(i));
      frames[f].chain.push_back(chains[f][i]);
    }
  std::vector<PairMatches> matches(2);
  matches[0].a = 0, matches[0].b = 2, matches[0].feats = {{2, 0}, {0, 1}};  // chain 2 ~ 4, chain 0 ~ 5
  matches[1].a = 1, matches[1].b = 2, matches[1].feats = {{2, 0}, {1, 1}};  // chain 3 ~ 4, chain 1 ~ 5
  for (int chunk : {1, 20000}) {
    Tracks T;
    TrackBuilder b(frames, matches, T, chunk);
    int units = 1;
    while (!b.step_unit()) ++units;
    INFO("chunk " << chunk << ", units " << units);
    if (chunk == 1) CHECK(units > 10);  // resumable: one feature or match per unit
    // Chains 2, 3, 4 make one track over the three frames. Chains 0, 1, 5 are one as well, but
    // it holds two corners in frames 0 and 1: those four are dropped, and one observation
    // left is no track.
    REQUIRE(T.count() == 1);
    CHECK(b.stats().conflicts_dropped == 4);
    REQUIRE(T.length(0) == 3);
    CHECK(T.begin(0)[0].frame == 0);
    CHECK(T.begin(0)[0].feat == 2);
    CHECK(T.begin(0)[1].frame == 1);
    CHECK(T.begin(0)[2].frame == 2);
    CHECK(T.begin(0)[2].x == 20.0f);
    CHECK(T.track_of[1][2] == 0);
    CHECK(T.track_of[0][0] == -1);
  }
}
