#include "algo/model/sfm.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "algo/model/scratch_scope.hpp"
#include "algo/model/triangulate.hpp"

namespace magpie::model {
namespace {

Vec3 ray(const Intrinsics& K, double x, double y) { return pixel_ray(K, x, y); }

bool dlt(const std::vector<Vec3>& rays, const std::vector<const BaCamera*>& cams, Vec3& X) {
  return triangulate_dlt(rays.data(), cams.data(), static_cast<int>(rays.size()), X);
}

double angle_deg(const Vec3& a, const Vec3& b) { return angle_between_deg(a, b); }

}  // namespace

Sfm::Sfm(const Tracks& tracks, int frames, const Intrinsics& K, const SfmParams& p, std::pmr::memory_resource* mr)
    : tracks_(tracks),
      frames_(frames),
      K_(K),
      p_(p),
      mr_(mr),
      cams_(static_cast<std::size_t>(frames), mr),
      registered_(static_cast<std::size_t>(frames), 0, mr),
      tried_at_(static_cast<std::size_t>(frames), -1, mr),
      X_(static_cast<std::size_t>(tracks.count()), Vec3::Zero(), mr),
      has_X_(static_cast<std::size_t>(tracks.count()), 0, mr),
      obs_ok_(tracks.obs.size(), 1, mr) {
  gate_px_ = p.max_reproj_px;
}

void Sfm::set_poses(const std::vector<Mat3>& R, const std::vector<Vec3>& t, const std::vector<bool>& have, PoseMode mode) {
  mode_ = mode;
  prior_centre_.assign(static_cast<std::size_t>(frames_), Vec3::Zero());
  prior_R_.assign(static_cast<std::size_t>(frames_), Mat3::Identity());
  has_prior_.assign(static_cast<std::size_t>(frames_), 0);
  for (int f = 0; f < frames_; ++f) {
    std::size_t i = static_cast<std::size_t>(f);
    if (i >= have.size() || !have[i]) continue;
    prior_centre_[i] = -R[i].transpose() * t[i];
    prior_R_[i] = R[i];
    has_prior_[i] = 1;
    cams_[i].R = R[i];
    cams_[i].t = t[i];
    cams_[i].fixed = mode == PoseMode::known;
    registered_[i] = 1;
    if (fixed_frame_ < 0) fixed_frame_ = f;
  }
  // With the priors in the adjustment they hold the gauge; fixing one camera would instead
  // make its prior error exact and bend the rest to it.
  if (fixed_frame_ >= 0 && !priors_in_ba()) cams_[static_cast<std::size_t>(fixed_frame_)].fixed = true;
}

void Sfm::set_adjusted(const std::vector<bool>& in_ba) {
  resect_.clear();
  for (int f = 0; f < frames_; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    if (!registered_[i] || (i < in_ba.size() && in_ba[i])) continue;
    registered_[i] = 0;
    resect_.push_back(f);
  }
}

void Sfm::set_priors(const std::vector<Mat3>& R, const std::vector<Vec3>& t) {
  for (std::size_t i = 0; i < has_prior_.size() && i < R.size() && i < t.size(); ++i) {
    if (!has_prior_[i]) continue;
    prior_R_[i] = R[i];
    prior_centre_[i] = -R[i].transpose() * t[i];
  }
}

StepState Sfm::step(const Budget& budget) {
  const auto idle = [&] { return ops_.empty() && !adjusting_; };
  do {
    if (phase_ == Phase::failed) return StepState::failed;
    if (phase_ == Phase::done && idle()) return StepState::done;
    unit(budget);
  } while (!budget.expired());
  if (phase_ == Phase::failed) return StepState::failed;
  return phase_ == Phase::done && idle() ? StepState::done : StepState::running;
}

void Sfm::unit(const Budget& budget) {
  if (adjusting_) {
    if (adjusting_->ba->step(budget) == StepState::done) end_adjust();
    return;
  }
  if (!ops_.empty()) {
    switch (ops_.front()) {
      case Op::adjust_short: begin_adjust(p_.ba_iterations); break;
      case Op::adjust_final: begin_adjust(p_.final_ba_iterations); break;
      case Op::filter: filter_observations(); break;
      case Op::align_to_prior: align_to_prior(); break;
      case Op::tighten_gate: gate_px_ = p_.max_reproj_px; break;
      case Op::resect:
        // One left-out frame per unit.
        if (op_pos_ < resect_.size()) {
          resect(resect_[op_pos_++]);
          if (op_pos_ < resect_.size()) return;
        }
        op_pos_ = 0;
        break;
      case Op::triangulate_all: {
        // A chunk of tracks per unit: 134 views give tens of thousands of tracks.
        const std::size_t count = static_cast<std::size_t>(tracks_.count());
        const std::size_t end = std::min(count, op_pos_ + 2000);
        for (std::size_t t = op_pos_; t < end; ++t)
          if (!has_X_[t]) triangulate(static_cast<int>(t));
        op_pos_ = end;
        if (op_pos_ < count) return;
        op_pos_ = 0;
        break;
      }
    }
    ops_.erase(ops_.begin());
    return;
  }
  switch (phase_) {
    case Phase::start:
      if (mode_ != PoseMode::none) {
        if (mode_ == PoseMode::prior) {
          gate_px_ = p_.prior_gate_px;
          for (Op op : {Op::triangulate_all, Op::adjust_final, Op::tighten_gate}) push(op);
        } else {
          push(Op::triangulate_all);
        }
        phase_ = Phase::final_ba;
        return;
      }
      if (cand_.empty()) {
        if (!start_candidates()) phase_ = Phase::failed;
        return;
      }
      if (cand_next_ < cand_.size()) {
        try_candidate(cand_[cand_next_++]);
        return;
      }
      phase_ = finish_initialise() ? Phase::grow : Phase::failed;
      return;
    case Phase::grow:
      if (!register_next()) phase_ = Phase::final_ba;
      return;
    case Phase::final_ba:
      for (Op op : {Op::filter, Op::adjust_final, Op::filter, Op::triangulate_all, Op::adjust_final, Op::filter}) push(op);
      if (mode_ == PoseMode::prior && (!priors_in_ba() || p_.prior_realign)) push(Op::align_to_prior);
      // The adjusted views' priors alone hold the gauge (the model sits off by their mean error,
      // 2 mm / sqrt(views)). Shifting it by the mean offset of all views from their priors once
      // they are placed did better on a synthetic 9-of-27 arc (points 1.03 -> 0.58 mm) but worse
      // on the rendered soup can, 45 of 134 (0.58 / 1.06 -> 0.65 / 1.16 mm): not done.
      if (!resect_.empty()) push(Op::resect);
      phase_ = Phase::done;  // finished once the queue above has drained
      return;
    case Phase::done:
    case Phase::failed:
      return;
  }
}

bool Sfm::start_candidates() {
  const int N = frames_;
  std::vector<int> common(static_cast<std::size_t>(N * N), 0);
  for (int t = 0; t < tracks_.count(); ++t)
    for (const Observation* a = tracks_.begin(t); a != tracks_.end(t); ++a)
      for (const Observation* b = a + 1; b != tracks_.end(t); ++b) ++common[static_cast<std::size_t>(a->frame * N + b->frame)];
  int best_n = 0, best_a = -1, best_b = -1;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      int n = common[static_cast<std::size_t>(a * N + b)];
      if (n > best_n) best_n = n, best_a = a, best_b = b;
      if (n >= p_.min_init_inliers) cand_.push_back({a, b, n});
    }
  if (cand_.empty()) {
    error_ = Error::make(Err::no_texture, "no view pair shares %d tracks (best: views %d-%d share %d)",
                         p_.min_init_inliers, best_a, best_b, best_n);
    return false;
  }
  std::sort(cand_.begin(), cand_.end(), [](const StartCandidate& x, const StartCandidate& y) { return x.n > y.n; });
  if (cand_.size() > 40) cand_.resize(40);
  return true;
}

void Sfm::try_candidate(const StartCandidate& c) {
  cv::Matx33d Km(K_.fx, 0, K_.cx, 0, K_.fy, K_.cy, 0, 0, 1);
  std::vector<cv::Point2d> pa, pb;
  for (int t = 0; t < tracks_.count(); ++t) {
    const Observation *oa = nullptr, *ob = nullptr;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o) {
      if (o->frame == c.a) oa = o;
      if (o->frame == c.b) ob = o;
    }
    if (oa && ob) {
      pa.emplace_back(oa->x, oa->y);
      pb.emplace_back(ob->x, ob->y);
    }
  }
  try {
    std::vector<std::uint8_t> mask;
    cv::Mat E = cv::findEssentialMat(pa, pb, Km, cv::RANSAC, 0.999, 1.0, mask);
    if (E.rows != 3) return;
    cv::Mat Rm, tm;
    int n = cv::recoverPose(E, pa, pb, Km, Rm, tm, mask);
    if (n < p_.min_init_inliers) return;
    BaCamera ca, cb;
    cv::cv2eigen(Rm, cb.R);
    cv::cv2eigen(tm, cb.t);
    Vec3 cbc = -cb.R.transpose() * cb.t;
    std::vector<double> ang;
    for (std::size_t i = 0; i < pa.size(); ++i) {
      if (!mask[i]) continue;
      Vec3 X;
      if (!dlt({ray(K_, pa[i].x, pa[i].y), ray(K_, pb[i].x, pb[i].y)}, {&ca, &cb}, X)) continue;
      ang.push_back(angle_deg(X, X - cbc));
    }
    if (ang.size() < static_cast<std::size_t>(p_.min_init_inliers)) return;
    std::nth_element(ang.begin(), ang.begin() + static_cast<long>(ang.size() / 2), ang.end());
    double med = ang[ang.size() / 2];
    if (med < p_.min_init_angle_deg) return;
    double score = n * std::min(1.0, med / 6.0);
    if (score > best_score_) {
      best_score_ = score;
      stats_.init_a = c.a;
      stats_.init_b = c.b;
      stats_.init_inliers = n;
      stats_.init_angle_deg = med;
      bestR_ = cb.R;
      bestt_ = cb.t;
    }
  } catch (const cv::Exception&) {
    // a degenerate pair is simply not a start candidate
  }
}

bool Sfm::finish_initialise() {
  if (best_score_ < 0) {
    error_ = Error::make(Err::too_few_views, "no start pair with %d inliers and %.1f deg parallax among %zu candidates",
                         p_.min_init_inliers, p_.min_init_angle_deg, cand_.size());
    return false;
  }
  std::size_t a = static_cast<std::size_t>(stats_.init_a), b = static_cast<std::size_t>(stats_.init_b);
  cams_[a] = BaCamera{Mat3::Identity(), Vec3::Zero(), true};
  cams_[b] = BaCamera{bestR_, bestt_, false};
  registered_[a] = registered_[b] = 1;
  fixed_frame_ = stats_.init_a;
  triangulate_tracks_of(stats_.init_b);
  push(Op::adjust_short);
  push(Op::filter);
  last_ba_registered_ = 2;
  return true;
}

bool Sfm::register_next() {
  // The unregistered view that sees the most reconstructed points.
  std::vector<int> seen(static_cast<std::size_t>(frames_), 0);
  for (int t = 0; t < tracks_.count(); ++t) {
    if (!has_X_[static_cast<std::size_t>(t)]) continue;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o)
      if (!registered_[static_cast<std::size_t>(o->frame)]) ++seen[static_cast<std::size_t>(o->frame)];
  }
  // A sparse ring's tracks are short (two or three views 20+ degrees apart), so a view may see
  // only a dozen points of the model when growth would otherwise stall: then the lower gate.
  int best = -1, min_inliers = p_.min_pnp_inliers;
  for (int gate : {p_.min_pnp_inliers, std::min(p_.min_pnp_inliers, p_.stall_pnp_inliers)}) {
    for (int f = 0; f < frames_; ++f) {
      std::size_t i = static_cast<std::size_t>(f);
      if (registered_[i] || seen[i] < gate) continue;
      if (tried_at_[i] >= 0 && seen[i] < tried_at_[i] * 5 / 4 + 10) continue;  // failed before; wait for more points
      if (best < 0 || seen[i] > seen[static_cast<std::size_t>(best)]) best = f;
    }
    min_inliers = gate;
    if (best >= 0) break;
  }
  if (best < 0) return false;

  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  std::vector<std::size_t> which;  // observation index
  for (int t = 0; t < tracks_.count(); ++t) {
    if (!has_X_[static_cast<std::size_t>(t)]) continue;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o)
      if (o->frame == best) {
        const Vec3& X = X_[static_cast<std::size_t>(t)];
        obj.emplace_back(X.x(), X.y(), X.z());
        img.emplace_back(o->x, o->y);
        which.push_back(static_cast<std::size_t>(o - tracks_.obs.data()));
      }
  }
  std::size_t bi = static_cast<std::size_t>(best);
  cv::Matx33d Km(K_.fx, 0, K_.cx, 0, K_.fy, K_.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inl;
  bool ok = false;
  try {
    ok = cv::solvePnPRansac(obj, img, Km, cv::noArray(), rvec, tvec, false, 500, static_cast<float>(p_.pnp_px), 0.999,
                            inl, cv::SOLVEPNP_AP3P);
    if (ok && static_cast<int>(inl.size()) >= min_inliers) {
      std::vector<cv::Point3d> o2;
      std::vector<cv::Point2d> i2;
      for (int k : inl) {
        o2.push_back(obj[static_cast<std::size_t>(k)]);
        i2.push_back(img[static_cast<std::size_t>(k)]);
      }
      cv::solvePnPRefineLM(o2, i2, Km, cv::noArray(), rvec, tvec);
    }
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || static_cast<int>(inl.size()) < min_inliers || inl.size() * 4 < obj.size()) {
    tried_at_[bi] = static_cast<int>(obj.size());
    return true;  // try another view
  }
  cv::Mat Rm;
  cv::Rodrigues(rvec, Rm);
  cv::cv2eigen(Rm, cams_[bi].R);
  cv::cv2eigen(tvec, cams_[bi].t);
  cams_[bi].fixed = false;
  registered_[bi] = 1;
  std::vector<std::uint8_t> is_in(obj.size(), 0);
  for (int k : inl) is_in[static_cast<std::size_t>(k)] = 1;
  for (std::size_t k = 0; k < which.size(); ++k) obs_ok_[which[k]] = is_in[k];
  triangulate_tracks_of(best);

  int reg = 0;
  for (std::uint8_t r : registered_) reg += r;
  if (reg >= last_ba_registered_ * p_.global_ba_growth || reg - last_ba_registered_ >= 4) {
    push(Op::adjust_short);
    push(Op::filter);
    last_ba_registered_ = reg;
  }
  return true;
}

void Sfm::triangulate_tracks_of(int frame) {
  for (int t = 0; t < tracks_.count(); ++t) {
    if (has_X_[static_cast<std::size_t>(t)]) continue;
    bool in = false;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o) in |= o->frame == frame;
    if (in) triangulate(t);
  }
}

bool Sfm::triangulate(int t) {
  std::vector<Vec3> rays;
  std::vector<const BaCamera*> cams;
  std::vector<std::size_t> idx;
  for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o) {
    std::size_t f = static_cast<std::size_t>(o->frame);
    if (!registered_[f]) continue;
    rays.push_back(ray(K_, o->x, o->y));
    cams.push_back(&cams_[f]);
    idx.push_back(static_cast<std::size_t>(o - tracks_.obs.data()));
  }
  if (rays.size() < 2) return false;
  Vec3 X;
  if (!dlt(rays, cams, X)) return false;
  // Each observation must agree; at least two agreeing ones with enough parallax make a point.
  int good = 0;
  double max_ang = 0;
  Vec3 first_c(0, 0, 0);
  bool have_first = false;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    Vec2 uv;
    const Observation& o = tracks_.obs[idx[i]];
    bool okp = project(K_, cams[i]->R, cams[i]->t, X, uv) &&
               (uv - Vec2(o.x, o.y)).norm() < gate_px_;
    obs_ok_[idx[i]] = okp;
    if (!okp) continue;
    ++good;
    Vec3 c = -cams[i]->R.transpose() * cams[i]->t;
    if (!have_first) {
      first_c = c;
      have_first = true;
    } else {
      max_ang = std::max(max_ang, angle_deg(X - first_c, X - c));
    }
  }
  if (good < 2 || max_ang < p_.tri_min_angle_deg) {
    for (std::size_t k : idx) obs_ok_[k] = 1;  // undecided: may triangulate later with more views
    return false;
  }
  X_[static_cast<std::size_t>(t)] = X;
  has_X_[static_cast<std::size_t>(t)] = 1;
  return true;
}

void Sfm::begin_adjust(int iterations) {
  Adjusting& A = adjusting_.emplace(mr_);
  A.cam_of.assign(static_cast<std::size_t>(frames_), -1);
  A.pt_of.assign(X_.size(), -1);
  A.cams.reserve(static_cast<std::size_t>(frames_));
  for (int f = 0; f < frames_; ++f)
    if (registered_[static_cast<std::size_t>(f)]) {
      A.cam_of[static_cast<std::size_t>(f)] = static_cast<int>(A.cams.size());
      A.cams.push_back(cams_[static_cast<std::size_t>(f)]);
    }
  std::size_t npts = 0, nobs = 0;
  for (int t = 0; t < tracks_.count(); ++t)
    if (has_X_[static_cast<std::size_t>(t)]) {
      ++npts;
      nobs += static_cast<std::size_t>(tracks_.length(t));
    }
  A.pts.reserve(npts);
  A.obs.reserve(nobs);
  for (int t = 0; t < tracks_.count(); ++t) {
    std::size_t ti = static_cast<std::size_t>(t);
    if (!has_X_[ti]) continue;
    int pi = static_cast<int>(A.pts.size());
    int n = 0;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o) {
      std::size_t k = static_cast<std::size_t>(o - tracks_.obs.data());
      int c = A.cam_of[static_cast<std::size_t>(o->frame)];
      if (c < 0 || !obs_ok_[k]) continue;
      A.obs.push_back({c, pi, Vec2(o->x, o->y)});
      ++n;
    }
    if (n == 0) continue;
    A.pt_of[ti] = pi;
    A.pts.push_back(X_[ti]);
  }
  if (priors_in_ba()) {
    const double cw = p_.prior_sigma_px / p_.prior_centre_sigma_m;
    const double rw = p_.prior_sigma_px / deg2rad(p_.prior_rot_sigma_deg);
    A.priors.assign(A.cams.size(), BaPrior{});
    for (int f = 0; f < frames_; ++f) {
      const std::size_t i = static_cast<std::size_t>(f);
      if (A.cam_of[i] < 0 || !has_prior_[i]) continue;
      A.priors[static_cast<std::size_t>(A.cam_of[i])] = BaPrior{prior_R_[i], prior_centre_[i], cw, rw};
    }
  }
  BaOptions opt;
  opt.max_iterations = iterations;
  opt.huber_px = p_.huber_px;
  opt.rel_tolerance = p_.ba_rel_tolerance;
  A.ba.emplace(A.cams, A.pts, A.obs, K_, opt, mr_, A.priors);
}

void Sfm::end_adjust() {
  Adjusting& A = *adjusting_;
  for (int f = 0; f < frames_; ++f)
    if (A.cam_of[static_cast<std::size_t>(f)] >= 0) {
      bool fixed = cams_[static_cast<std::size_t>(f)].fixed;
      cams_[static_cast<std::size_t>(f)] = A.cams[static_cast<std::size_t>(A.cam_of[static_cast<std::size_t>(f)])];
      cams_[static_cast<std::size_t>(f)].fixed = fixed;
    }
  for (std::size_t t = 0; t < X_.size(); ++t)
    if (A.pt_of[t] >= 0) X_[t] = A.pts[static_cast<std::size_t>(A.pt_of[t])];
  ++stats_.ba_runs;
  stats_.rms_px = A.ba->report().rms_after;
  stats_.observations_used = A.ba->report().observations;
  adjusting_.reset();
}

// Only with the pose priors off (SfmParams sigmas <= 0) or prior_realign: the adjustment then
// fixes one camera and leaves the rest of the gauge (scale, and the fixed camera's own prior
// error) free; the arm's priors are metric and unbiased in the world, so the refined model is
// put back onto them by the similarity that best maps the refined camera centres onto the
// prior centres (Umeyama).
void Sfm::align_to_prior() {
  std::vector<int> use;
  for (int f = 0; f < frames_; ++f)
    if (registered_[static_cast<std::size_t>(f)] && has_prior_[static_cast<std::size_t>(f)]) use.push_back(f);
  if (use.size() < 3) return;
  Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(use.size())), dst(3, static_cast<Eigen::Index>(use.size()));
  for (std::size_t k = 0; k < use.size(); ++k) {
    src.col(static_cast<Eigen::Index>(k)) = camera_centre(cams_[static_cast<std::size_t>(use[k])]);
    dst.col(static_cast<Eigen::Index>(k)) = prior_centre_[static_cast<std::size_t>(use[k])];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
  const Mat3 sR = T.topLeftCorner<3, 3>();
  const double s = std::cbrt(sR.determinant());
  if (!(s > 0.5 && s < 2.0)) return;  // not a correction but a failure: keep the adjustment
  const Mat3 Rs = sR / s;
  const Vec3 ts = T.topRightCorner<3, 1>();
  for (int f = 0; f < frames_; ++f) {
    BaCamera& c = cams_[static_cast<std::size_t>(f)];
    if (!registered_[static_cast<std::size_t>(f)]) continue;
    const Vec3 centre = sR * camera_centre(c) + ts;
    c.R = c.R * Rs.transpose();
    c.t = -c.R * centre;
  }
  for (std::size_t t = 0; t < X_.size(); ++t)
    if (has_X_[t]) X_[t] = sR * X_[t] + ts;
}

void Sfm::resect(int frame) {
  const std::size_t fi = static_cast<std::size_t>(frame);
  std::vector<Vec3> X;
  std::vector<Vec2> uv;
  std::vector<std::size_t> which;
  auto gather = [&](int t) {
    if (t < 0 || !has_X_[static_cast<std::size_t>(t)]) return;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o)
      if (o->frame == frame) {
        X.push_back(X_[static_cast<std::size_t>(t)]);
        uv.emplace_back(o->x, o->y);
        which.push_back(static_cast<std::size_t>(o - tracks_.obs.data()));
      }
  };
  // The frame's own index of its tracks when the tracks have one (build_tracks), else all.
  if (fi < tracks_.track_of.size()) {
    for (const std::int32_t t : tracks_.track_of[fi]) gather(t);
  } else {
    for (int t = 0; t < tracks_.count(); ++t) gather(t);
  }
  BaCamera& cam = cams_[fi];
  cam.fixed = false;
  // The prior as in the adjustments; a view that sees too few points keeps it.
  if (X.size() >= 12) {
    BaPrior prior;
    if (priors_in_ba() && has_prior_[fi])
      prior = BaPrior{prior_R_[fi], prior_centre_[fi], p_.prior_sigma_px / p_.prior_centre_sigma_m,
                      p_.prior_sigma_px / deg2rad(p_.prior_rot_sigma_deg)};
    refine_pose(cam, X, uv, K_, priors_in_ba() ? &prior : nullptr, p_.huber_px, 10);
  }
  for (std::size_t k = 0; k < which.size(); ++k) {
    Vec2 q;
    obs_ok_[which[k]] = project(K_, cam.R, cam.t, X[k], q) && (q - uv[k]).norm() < gate_px_;
  }
  registered_[fi] = 1;
  ++stats_.registered;
}

void Sfm::filter_observations() {
  int reg = 0, npts = 0;
  for (std::uint8_t r : registered_) reg += r;
  for (int t = 0; t < tracks_.count(); ++t) {
    std::size_t ti = static_cast<std::size_t>(t);
    if (!has_X_[ti]) continue;
    int good = 0;
    for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o) {
      std::size_t k = static_cast<std::size_t>(o - tracks_.obs.data());
      std::size_t f = static_cast<std::size_t>(o->frame);
      if (!registered_[f]) continue;
      Vec2 uv;
      bool okp = project(K_, cams_[f].R, cams_[f].t, X_[ti], uv) && (uv - Vec2(o->x, o->y)).norm() < gate_px_;
      obs_ok_[k] = okp;
      good += okp;
    }
    if (good < 2) {
      has_X_[ti] = 0;
      for (const Observation* o = tracks_.begin(t); o != tracks_.end(t); ++o)
        obs_ok_[static_cast<std::size_t>(o - tracks_.obs.data())] = 1;
    } else {
      ++npts;
    }
  }
  stats_.registered = reg;
  stats_.points = npts;
}

}  // namespace magpie::model
