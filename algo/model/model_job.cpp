#include "algo/model/model_job.hpp"

#include <algorithm>
#include <cmath>
#include <new>

#include "algo/model/triangulate.hpp"

namespace magpie::model {
namespace {

ModelConfig wide_baseline(ModelConfig cfg, int frames) {
  if (!cfg.streaming && !cfg.tracker.sequential && frames <= cfg.wide_max_frames) cfg.tracker.descriptor = Descriptor::rootsift;
  return cfg;
}

}  // namespace

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::track: return "track";
    case Stage::match: return "match";
    case Stage::tracks: return "tracks";
    case Stage::sfm: return "sfm";
    case Stage::loop: return "loop";
    case Stage::refine: return "refine";
    case Stage::dense: return "dense";
    case Stage::done: return "done";
    case Stage::failed: return "failed";
  }
  return "?";
}

ModelJob::ModelJob(const FrameSource& src, Arena& arena, ModelConfig cfg)
    : src_(src), arena_(arena), mr_(arena), cfg_(wide_baseline(std::move(cfg), src.count())), tracker_(cfg_.tracker, cfg_.K), points_(&mr_), expand_views_(&mr_), seed_offsets_(&mr_), visibility_cams_(&mr_) {
  sum_.frames = src_.count();
  sum_.arena_capacity = arena_.capacity();
  capture_open_ = cfg_.streaming;
  cap_ = cfg_.streaming ? std::max(cfg_.max_frames, 2) : std::max(src_.count(), 1);
  unit_cost_us_.fill(-1);
}

Status ModelJob::add_pose(const Mat3& R, const Vec3& t) {
  if (!capture_open_) return Error::make(Err::busy, "capture has ended");
  if (static_cast<int>(cfg_.given_R.size()) >= cap_)
    return Error::make(Err::out_of_range, "more than %d frames", cap_);
  cfg_.given_R.push_back(R);
  cfg_.given_t.push_back(t);
  return ok_status();
}

bool ModelJob::registered(int f) const {
  return (sfm1_ || sfm2_) && f >= 0 && f < frames() && sfm().registered(f);
}
const BaCamera& ModelJob::camera(int f) const { return sfm().camera(f); }

double ModelJob::progress() const {
  int n = std::max(1, frames());
  switch (stage_) {
    case Stage::track: return 0.3 * static_cast<double>(features_.size()) / n;
    case Stage::match: if (retrieve_row_ >= 0) return 0.3;
      return 0.3 + 0.1 * static_cast<double>(todo_next_) / static_cast<double>(std::max<std::size_t>(1, todo_.size()));
    case Stage::tracks: return 0.4;
    case Stage::sfm: return 0.4 + 0.2 * (sfm1_ ? sfm1_->stats().registered : 0) / n;
    case Stage::loop:
    case Stage::refine: return 0.6;
    case Stage::dense: return 0.65 + 0.35 * static_cast<double>(todo_next_) / static_cast<double>(std::max<std::size_t>(1, todo_.size()));
    case Stage::done: return 1.0;
    case Stage::failed: return 1.0;
  }
  return 0;
}

void ModelJob::fail(const Error& e) {
  error_ = e;
  stage_ = Stage::failed;
}

StepState ModelJob::step(const Budget& budget) {
  if (stage_ == Stage::done) return StepState::done;
  if (stage_ == Stage::failed) return StepState::failed;
  waiting_ = false;
  try {
    // One clock reading per unit: the end of one unit is the start of the next and the test of
    // the deadline (a thread-CPU clock is a system call).
    std::uint64_t t0 = budget.now ? budget.now(budget.ctx) : 0;
    bool expired = false, ran = false;
    do {
      // The slice guard: after the slice's first unit (which always runs, so every slice makes
      // progress), a unit whose kind lately cost more than the time left waits for the next
      // slice; a kind that has not run yet is taken to cost as much as the dearest kind so far.
      // The deadline is then kept to within a unit's variation, not a whole unit: the control
      // tasks get their share of the tick back on time.
      const int kind = unit_kind();
      if (cfg_.slice_guard && ran && kind >= 0 && budget.now &&
          static_cast<double>(t0) + expected_cost_us(kind) > static_cast<double>(budget.deadline_us)) {
        ++sum_.deferred_units;
        break;
      }
      Stage s = stage_;
      unit(budget);
      ran = true;
      if (budget.now) {
        const std::uint64_t t1 = budget.now(budget.ctx);
        if (kind >= 0) {
          const double took = static_cast<double>(t1 - t0);
          double& c = unit_cost_us_[static_cast<std::size_t>(kind)];
          c = took >= c ? took : c + (took - c) / 8;
          dearest_unit_us_ = std::max(dearest_unit_us_, c);

        }
        sum_.stage_us[static_cast<int>(s)] += static_cast<double>(t1 - t0);
        if (t1 > budget.deadline_us && static_cast<double>(t1 - budget.deadline_us) > sum_.max_late_us) {
          sum_.max_late_us = static_cast<double>(t1 - budget.deadline_us);
          sum_.max_late_stage = s;
        }
        expired = t1 >= budget.deadline_us;
        t0 = t1;
      }
    } while (stage_ != Stage::done && stage_ != Stage::failed && !waiting_ && !expired);
  } catch (const std::bad_alloc&) {
    fail(Error::make(Err::pool_exhausted, "%s", mr_.last_failure()[0] ? mr_.last_failure() : "out of memory"));
  }
  sum_.arena_high_water = arena_.high_water();
  if (stage_ == Stage::failed) return StepState::failed;
  return stage_ == Stage::done ? StepState::done : StepState::running;
}

double ModelJob::expected_cost_us(int kind) const {
  const double c = unit_cost_us_[static_cast<std::size_t>(kind)];
  return c >= 0 ? c : dearest_unit_us_;
}

int ModelJob::unit_kind() const {
  switch (stage_) {
    case Stage::track:
      if (match_job_) return kStages + match_job_->phase_index();
      if (todo_next_ < todo_.size()) return kStages;  // a queued pair's first matching unit
      if (!tracker_.in_frame()) return kStages + PairMatchJob::kPhases;  // a frame's load and start
      return kStages + PairMatchJob::kPhases + 1 + tracker_.phase_index();
    case Stage::match:
    case Stage::loop:
      if (match_job_) return kStages + match_job_->phase_index();
      return static_cast<int>(stage_);
    case Stage::sfm:
    case Stage::refine: return -1;
    case Stage::dense:
      // Gathering a pair and triangulating its features are units; filling it, segmenting and
      // refining take the budget.
      if (refiner_ || expander_ || (!dense_in_ && todo_next_ >= todo_.size()) || (dense_in_ && dense_pair_)) return -1;
      return static_cast<int>(Stage::dense);
    default: return static_cast<int>(stage_);
  }
}

void ModelJob::unit(const Budget& budget) {
  const int N = frames();
  switch (stage_) {
    case Stage::track:
      return track_unit();
    case Stage::match:
    case Stage::loop: {
      if (stage_ == Stage::match && retrieve_row_ >= 0) {
        int a = retrieve_row_++;
        for (int b = a + 1; b < N; ++b)
          similarity_[static_cast<std::size_t>(a * N + b)] = similarity_[static_cast<std::size_t>(b * N + a)] =
              coarse_similarity(features_[static_cast<std::size_t>(a)], features_[static_cast<std::size_t>(b)],
                                cfg_.retrieval_features, cfg_.match);
        if (retrieve_row_ == N) {
          retrieve_row_ = -1;
          // Each frame's best partners; a pair chosen by either side is matched once.
          std::vector<std::uint8_t> pick(static_cast<std::size_t>(N * N), 0);
          for (int i = 0; i < N; ++i) {
            std::vector<int> order;
            for (int j = 0; j < N; ++j)
              if (j != i && similarity_[static_cast<std::size_t>(i * N + j)] >= cfg_.retrieval_min) order.push_back(j);
            std::sort(order.begin(), order.end(), [&](int x, int y) {
              return similarity_[static_cast<std::size_t>(i * N + x)] > similarity_[static_cast<std::size_t>(i * N + y)];
            });
            for (std::size_t k = 0; k < order.size() && static_cast<int>(k) < cfg_.retrieval_partners; ++k)
              pick[static_cast<std::size_t>(std::min(i, order[k]) * N + std::max(i, order[k]))] = 1;
          }
          for (int i = 0; i < N; ++i)
            for (int j = i + 1; j < N; ++j)
              if (pick[static_cast<std::size_t>(i * N + j)]) todo_.emplace_back(i, j);
        }
        return;
      }
      if (match_unit() || stage_ == Stage::failed) return;
      if (stage_ == Stage::match) {
        stage_ = Stage::tracks;
        return;
      }
      // Loop closure found new links: rebuild tracks and re-triangulate with the poses so far.
      if (sum_.loop_pairs == 0) {
        start_dense();
        return;
      }
      if (!builder_) builder_.emplace(features_, matches_, tracks2_.emplace(&mr_));
      if (!builder_->step_unit()) return;
      sum_.tracks = builder_->stats().tracks;
      builder_.reset();
      std::vector<Mat3> R(static_cast<std::size_t>(N));
      std::vector<Vec3> t(static_cast<std::size_t>(N));
      std::vector<bool> have(static_cast<std::size_t>(N), false);
      for (int f = 0; f < N; ++f)
        if (sfm1_->registered(f)) {
          R[static_cast<std::size_t>(f)] = sfm1_->camera(f).R;
          t[static_cast<std::size_t>(f)] = sfm1_->camera(f).t;
          have[static_cast<std::size_t>(f)] = true;
        }
      // The first pass's poses seed the second. From images alone they are in arbitrary units,
      // so they must not become metric soft priors (sigma 0: free gauge, then a similarity
      // back onto them); arm priors keep their weights.
      SfmParams refine = cfg_.sfm;
      if (cfg_.poses == PoseMode::none) refine.prior_centre_sigma_m = refine.prior_rot_sigma_deg = 0;
      sfm2_.emplace(*tracks2_, N, cfg_.K, refine, &mr_);
      sfm2_->set_poses(R, t, have, cfg_.poses == PoseMode::known ? PoseMode::known : PoseMode::prior);
      if (cfg_.poses == PoseMode::prior) sfm2_->set_priors(cfg_.given_R, cfg_.given_t);
      stage_ = Stage::refine;
      return;
    }
    case Stage::tracks: {
      if (!builder_) builder_.emplace(features_, matches_, tracks1_.emplace(&mr_));
      if (!builder_->step_unit()) return;
      sum_.tracks = builder_->stats().tracks;
      builder_.reset();
      sfm1_.emplace(*tracks1_, N, cfg_.K, cfg_.sfm, &mr_);
      if (cfg_.poses != PoseMode::none) {
        if (cfg_.given_R.size() != static_cast<std::size_t>(N) || cfg_.given_t.size() != static_cast<std::size_t>(N))
          return fail(Error::make(Err::bad_argument, "poses %s: %zu poses for %d frames",
                                  cfg_.poses == PoseMode::known ? "known" : "prior", cfg_.given_R.size(), N));
        sfm1_->set_poses(cfg_.given_R, cfg_.given_t, std::vector<bool>(static_cast<std::size_t>(N), true), cfg_.poses);
        if (cfg_.poses == PoseMode::prior) {
          std::vector<bool> adjust(static_cast<std::size_t>(N));
          for (int f = 0; f < N; ++f) adjust[static_cast<std::size_t>(f)] = keyframe(f);
          sfm1_->set_adjusted(adjust);
        }
      }
      stage_ = Stage::sfm;
      return;
    }
    case Stage::sfm: {
      StepState s = sfm1_->step(budget);
      if (s == StepState::failed) return fail(sfm1_->error());
      if (s == StepState::done) {
        sum_.registered = sfm1_->stats().registered;
        sum_.sparse_points = sfm1_->stats().points;
        sum_.rms_px = sfm1_->stats().rms_px;
        if (sum_.registered < std::max(2.0, cfg_.min_registered_fraction * N))
          return fail(Error::make(Err::too_few_views, "%d of %d views registered (%d tracks, %d points)",
                                  sum_.registered, N, sum_.tracks, sum_.sparse_points));
        start_loop();
      }
      return;
    }
    case Stage::refine: {
      StepState s = sfm2_->step(budget);
      if (s == StepState::failed) return fail(sfm2_->error());
      if (s == StepState::done) {
        sum_.registered = sfm2_->stats().registered;
        sum_.sparse_points = sfm2_->stats().points;
        sum_.rms_px = sfm2_->stats().rms_px;
        start_dense();
      }
      return;
    }
    case Stage::dense: {
      if (visibility_) {
        if (visibility_->step(budget) == StepState::running) return;
        sum_.visibility = visibility_->stats();
        sum_.dense_points = static_cast<long>(points_.size());
        visibility_.reset();
        start_normal_pass();
        return;
      }
      if (normal_pass_) {
        if (normal_pass_->step(budget) == StepState::running) return;
        sum_.normals = normal_pass_->stats();
        normal_pass_.reset();
        stage_ = Stage::done;
        return;
      }
      if (expander_) {
        if (expander_->step(budget) == StepState::running) return;
        sum_.expand = expander_->stats();
        sum_.dense_points = static_cast<long>(points_.size());
        expander_.reset();
        expand_views_.clear();
        expanded_ = true;
        if (cfg_.expand.refine_after && sum_.expand.textured + sum_.expand.plain > 0) refiner_.emplace(points_, cfg_.refine, &mr_);
        else finish_model();
        return;
      }
      if (refiner_) {
        if (refiner_->step(budget) == StepState::running) return;
        (expanded_ ? sum_.refine_after_expand : sum_.refine) = refiner_->stats();
        sum_.dense_points = static_cast<long>(points_.size());
        refiner_.reset();
        if (cfg_.expand.enabled && !expanded_) return start_expand();
        finish_model();
        return;
      }
      if (!dense_in_ && todo_next_ >= todo_.size()) {
        if (cfg_.crop) {
          // Desk-plane segmentation around the object position (a radius crop without a plane),
          // in bounded units until each slice's deadline.
          if (!segmenter_) {
            DeskSegmentParams dp = cfg_.segment;
            dp.radius = cfg_.crop_radius;
            segmenter_.emplace(points_, cfg_.crop_centre, dp, &mr_);
            return;
          }
          if (segmenter_->step(budget) == StepState::running) return;
          sum_.segment = segmenter_->stats();
          sum_.dense_points = static_cast<long>(points_.size());
          // The texture of the object's own surface (object_texture.hpp), a chunk of points a unit.
          if (cfg_.min_texture_share > 0 && !texture_checked_) {
            if (!texture_probe_) {
              load_kept_views();
              if (stage_ == Stage::failed) return;
              texture_probe_.emplace(std::span<const pc::OrientedPoint>(points_.data(), points_.size()),
                                     std::span<const ExpandView>(expand_views_.data(), expand_views_.size()), cfg_.K,
                                     cfg_.texture);
              return;
            }
            if (texture_probe_->step(budget) == StepState::running) return;
            sum_.texture = texture_probe_->stats();
            texture_probe_.reset();
            texture_checked_ = true;
          }
          if (cfg_.min_texture_share > 0 && sum_.texture.share() < cfg_.min_texture_share)
            return fail(Error::make(Err::no_texture,
                                    "object's surface %.1f %% textured (need %.0f %%; %ld of %ld points looked at, %ld on it)",
                                    100 * sum_.texture.share(), 100 * cfg_.min_texture_share, sum_.texture.textured,
                                    sum_.texture.samples, sum_.segment.kept));
          const long need = std::max(cfg_.min_object_points, cfg_.min_object_points_per_pair * sum_.dense_pairs);
          if (sum_.segment.kept < need)
            return fail(Error::make(Err::no_texture,
                                    "%ld model points on the object after desk segmentation (need %ld over %d dense "
                                    "pairs; %ld on the desk or outside the crop; median %d features per frame)",
                                    sum_.segment.kept, need, sum_.dense_pairs, sum_.segment.removed, sum_.median_features));
        }
        // Normals from the merged neighbourhood, on the segmented object (the firmware's model).
        // Without a crop (the CLI's scenes) the pair normals stay: a refit normal is oriented
        // like its triangle's but 0.2 % of the temple's then face none of its cameras.
        if (!cfg_.crop) stage_ = Stage::done;
        else {
          refiner_.emplace(points_, cfg_.refine, &mr_);
          if (cfg_.expand.enabled) refiner_->set_plane_offsets(&seed_offsets_);
        }
        return;
      }
      // Three units per pair at least: gather its correspondences, triangulate them (Subdiv2D
      // in DensePair's constructor), then fill triangles until each slice's deadline.
      if (!dense_in_) return begin_dense_pair();
      if (!dense_pair_) {
        dense_pair_.emplace(*dense_in_, cfg_.K, cfg_.dense);
        return;
      }
      const StepState ds = dense_pair_->step(budget, points_, sum_.dense);
      if (ds == StepState::failed) return fail(dense_pair_->error());
      if (ds == StepState::running) return;
      dense_pair_.reset();
      dense_in_.reset();
      dense_a_.reset();
      dense_b_.reset();
      ++sum_.dense_pairs;
      sum_.dense_points = static_cast<long>(points_.size());
      return;
    }
    case Stage::done:
    case Stage::failed:
      return;
  }
}

// Sequential frames: each new frame is matched with its predecessors as soon as it is tracked,
// before the next frame is begun.
void ModelJob::track_unit() {
  if (match_unit() || stage_ == Stage::failed) return;
  if (features_.empty() && !tracker_.in_frame()) {
    features_.reserve(static_cast<std::size_t>(cap_));
    matched_.assign(static_cast<std::size_t>(cap_) * static_cast<std::size_t>(cap_), 0);
  }
  if (!tracker_.in_frame()) {
    const int i = static_cast<int>(features_.size());
    if (i >= src_.count()) {
      if (capture_open_) {
        waiting_ = true;
        return;
      }
      return finish_tracking();
    }
    if (i >= cap_) return fail(Error::make(Err::out_of_range, "more than %d frames", cap_));
    auto fr = src_.load(i);
    if (!fr) return fail(fr.error());
    track_frame_.emplace(std::move(*fr));
    features_.emplace_back(&mr_);
    Status s = tracker_.begin_frame(track_frame_->gray, features_.back(), keyframe(i), birth_roi(i));
    if (!s) return fail(s.error());
    return;
  }
  auto r = tracker_.step_unit();
  if (!r) return fail(r.error());
  sum_.max_unit_points = std::max(sum_.max_unit_points, tracker_.last_work().points);
  sum_.max_unit_pixels = std::max(sum_.max_unit_pixels, tracker_.last_work().pixels);
  if (!*r) return;
  track_frame_.reset();
  const int i = static_cast<int>(features_.size()) - 1;
  sum_.features += features_.back().size();
  sum_.frames = static_cast<int>(features_.size());
  if (cfg_.tracker.sequential && keyframe(i)) queue_pairs_of(i);
}

// The object's image region in frame f (ModelConfig::birth_roi_m), from its prior pose.
cv::Vec3f ModelJob::birth_roi(int f) const {
  if (cfg_.birth_roi_m <= 0 || !cfg_.crop || cfg_.poses == PoseMode::none || static_cast<int>(cfg_.given_R.size()) <= f)
    return {};
  const Vec3 c = cfg_.given_R[static_cast<std::size_t>(f)] * cfg_.crop_centre + cfg_.given_t[static_cast<std::size_t>(f)];
  if (c.z() <= cfg_.birth_roi_m) return {};
  return {static_cast<float>(cfg_.K.fx * c.x() / c.z() + cfg_.K.cx), static_cast<float>(cfg_.K.fy * c.y() / c.z() + cfg_.K.cy),
          static_cast<float>(cfg_.K.fx * cfg_.birth_roi_m / c.z())};
}

// A new keyframe is matched with the previous match_window keyframes and, with arm priors,
// with up to loop_per_frame earlier keyframes that look at the same side (loop closure: the
// next ring, the start of this one), nearest axes first.
void ModelJob::queue_pairs_of(int f) {
  const int nk = static_cast<int>(keyframes_.size());
  for (int k = std::max(0, nk - cfg_.match_window); k < nk; ++k) todo_.emplace_back(keyframes_[static_cast<std::size_t>(k)], f);
  if (loop_from_given() && static_cast<int>(cfg_.given_R.size()) > f) {
    const Vec3 zf = cfg_.given_R[static_cast<std::size_t>(f)].row(2).transpose();
    std::vector<std::pair<double, int>> cand;
    for (int k = 0; k < nk - cfg_.match_window; ++k) {
      const int a = keyframes_[static_cast<std::size_t>(k)];
      const double ang = angle_between_deg(cfg_.given_R[static_cast<std::size_t>(a)].row(2).transpose(), zf);
      if (ang < cfg_.loop_max_deg) cand.emplace_back(ang, a);
    }
    std::sort(cand.begin(), cand.end());
    for (std::size_t k = 0; k < cand.size() && static_cast<int>(k) < cfg_.loop_per_frame; ++k) todo_.emplace_back(cand[k].second, f);
  }
  keyframes_.push_back(f);
}

bool ModelJob::match_unit() {
  if (!match_job_) {
    if (todo_next_ >= todo_.size()) return false;
    auto [a, b] = todo_[todo_next_++];
    match_job_.emplace(a, features_[static_cast<std::size_t>(a)], b, features_[static_cast<std::size_t>(b)], cfg_.match);
  }
  auto r = match_job_->step_unit();
  if (!r) {
    match_job_.reset();
    fail(r.error());
    return true;
  }
  const long w = match_job_->last_work();
  sum_.max_unit_compares = std::max(sum_.max_unit_compares, w);
  if (!*r) return true;
  PairMatches m = match_job_->take();
  match_job_.reset();
  matched_[cell(m.a, m.b)] = matched_[cell(m.b, m.a)] = 1;
  if (!m.feats.empty()) {
    sum_.matches += static_cast<int>(m.feats.size());
    if (stage_ == Stage::loop) ++sum_.loop_pairs; else ++sum_.pairs_matched;
    matches_.push_back(std::move(m));
  }
  return true;
}

void ModelJob::finish_tracking() {
  const int N = static_cast<int>(features_.size());
  sum_.frames = N;
  if (N < 2) return fail(Error::make(Err::too_few_views, "%d images given, at least 2 needed", N));
  std::vector<int> n;
  for (const auto& f : features_) n.push_back(f.size());
  std::nth_element(n.begin(), n.begin() + N / 2, n.end());
  sum_.median_features = n[static_cast<std::size_t>(N / 2)];
  if (sum_.median_features < cfg_.min_features)
    return fail(Error::make(Err::no_texture, "median %d features per frame (need %d) over %d frames",
                            sum_.median_features, cfg_.min_features, N));
  start_match();
}

void ModelJob::start_match() {
  const int N = frames();
  if (cfg_.tracker.sequential) {
    // The window pairs were queued while tracking; the rest of the queue is matched here.
  } else if (cfg_.tracker.descriptor == Descriptor::rootsift) {
    todo_.clear();
    todo_next_ = 0;
    for (int a = 0; a < N; ++a)
      for (int b = a + 1; b < N; ++b) todo_.emplace_back(a, b);
  } else {
    todo_.clear();
    todo_next_ = 0;
    similarity_.assign(static_cast<std::size_t>(N * N), 0);
    retrieve_row_ = 0;
  }
  stage_ = Stage::match;
}

void ModelJob::begin_dense_pair() {
  auto [a, b] = todo_[todo_next_++];
  auto fa = src_.load(a);
  if (!fa) return fail(fa.error());
  auto fb = src_.load(b);
  if (!fb) return fail(fb.error());
  dense_a_.emplace(std::move(*fa));
  dense_b_.emplace(std::move(*fb));
  const Sfm& S = sfm();
  const Tracks& T = S.tracks();
  DensePairInput& in = dense_in_.emplace();
  in.a = &*dense_a_;
  in.b = &*dense_b_;
  in.ca = S.camera(a);
  in.cb = S.camera(b);
  // The tracks of a's features (a frame holds a few thousand; the model tens of thousands).
  for (const std::int32_t t : T.track_of[static_cast<std::size_t>(a)]) {
    if (t < 0 || !S.has_point(t)) continue;
    const Observation *oa = nullptr, *ob = nullptr;
    for (const Observation* o = T.begin(t); o != T.end(t); ++o) {
      if (!S.obs_ok(static_cast<std::size_t>(o - T.obs.data()))) continue;
      if (o->frame == a) oa = o;
      if (o->frame == b) ob = o;
    }
    // Optionally a point seen in a whose track ended before b is a corner too, at its
    // projection in b (the dense match is refined from it and checked against the plane).
    Vec2 qb;
    if (!oa || (!ob && (!cfg_.dense_project_corners || !project(cfg_.K, in.cb.R, in.cb.t, S.point(t), qb)))) continue;
    if (ob) qb = Vec2(ob->x, ob->y);
    in.pa.emplace_back(oa->x, oa->y);
    in.pb.emplace_back(static_cast<float>(qb.x()), static_cast<float>(qb.y()));
    in.X.push_back(S.point(t));
    in.projected.push_back(ob == nullptr);
  }
}

// The kept, registered views and the floor (the desk plane when segmentation found it) for
// the patch expansion (expand.hpp); one unit (each view is a header on the source's pixels).
void ModelJob::load_kept_views() {
  if (!expand_views_.empty()) return;
  const Sfm& S = sfm();
  for (int f = 0; f < frames(); ++f) {
    if (!S.registered(f) || !src_.keeps(f)) continue;
    auto fr = src_.load(f);
    if (!fr) return fail(fr.error());
    expand_views_.push_back({std::move(*fr), S.camera(f)});
  }
}

void ModelJob::finish_model() {
  if (!cfg_.visibility.enabled) return start_normal_pass();
  // The registered views the store kept (those the dense pairs and the expansion used).
  const Sfm& S = sfm();
  int width = 0, height = 0;
  visibility_cams_.clear();
  for (int f = 0; f < frames(); ++f) {
    if (!S.registered(f) || !src_.keeps(f)) continue;
    if (width == 0) {
      auto fr = src_.load(f);
      if (!fr) return fail(fr.error());
      width = fr->gray.cols, height = fr->gray.rows;
    }
    visibility_cams_.push_back(S.camera(f));
  }
  visibility_.emplace(points_, std::span<const BaCamera>(visibility_cams_.data(), visibility_cams_.size()), cfg_.K,
                      width, height, cfg_.visibility, &mr_);
}

void ModelJob::start_normal_pass() {
  if (cfg_.normals.enabled) normal_pass_.emplace(points_, cfg_.normals, &mr_);
  else stage_ = Stage::done;
}

void ModelJob::start_expand() {
  load_kept_views();
  if (stage_ == Stage::failed) return;
  ExpandFloor fl;
  fl.plane = sum_.segment.plane_found;
  fl.up = sum_.segment.plane_found ? sum_.segment.normal : cfg_.segment.up.squaredNorm() > 0 ? cfg_.segment.up : Vec3::UnitZ();
  fl.offset = sum_.segment.offset;
  fl.centre = cfg_.crop_centre;
  fl.radius = cfg_.crop_radius;
  expander_.emplace(points_, std::span<const ExpandView>(expand_views_.data(), expand_views_.size()), cfg_.K, cfg_.expand,
                    fl, std::span<const float>(seed_offsets_.data(), seed_offsets_.size()), &mr_);
}

void ModelJob::start_loop() {
  if (loop_from_given()) return start_dense();  // loop pairs were matched while tracking
  const int N = frames();
  todo_.clear();
  todo_next_ = 0;
  struct C {
    int a, b;
    double ang;
  };
  std::vector<C> cand;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      if (!sfm1_->registered(a) || !sfm1_->registered(b) || matched_[cell(a, b)]) continue;
      Vec3 za = sfm1_->camera(a).R.row(2).transpose(), zb = sfm1_->camera(b).R.row(2).transpose();
      double ang = angle_between_deg(za, zb);
      if (ang < cfg_.loop_max_deg) cand.push_back({a, b, ang});
    }
  std::sort(cand.begin(), cand.end(), [](const C& x, const C& y) { return x.ang < y.ang; });
  if (static_cast<int>(cand.size()) > cfg_.loop_max_pairs) cand.resize(static_cast<std::size_t>(cfg_.loop_max_pairs));
  for (const C& c : cand) todo_.emplace_back(c.a, c.b);
  stage_ = Stage::loop;
}

void ModelJob::start_dense() {
  stage_ = Stage::dense;
  todo_.clear();
  todo_next_ = 0;
  if (!cfg_.dense_enabled) {
    stage_ = Stage::done;
    return;
  }
  points_.reserve(cfg_.max_points);
  const int N = frames();
  const Sfm& S = sfm();
  // For every view, its best partner: most shared points among views within the parallax range.
  const Tracks& T = S.tracks();
  // Only frames whose pixels the source still holds can be densified (a frame store may keep
  // a subset of a long stream: FrameSource::keeps). Pairs are counted among those only: a
  // stream's KLT tracks run over dozens of frames, and the pairs grow with the square.
  std::vector<std::uint8_t> use(static_cast<std::size_t>(N));
  for (int f = 0; f < N; ++f) use[static_cast<std::size_t>(f)] = S.registered(f) && src_.keeps(f);
  auto usable = [&](int f) { return use[static_cast<std::size_t>(f)] != 0; };
  std::vector<int> common(static_cast<std::size_t>(N * N), 0);
  std::vector<int> seen;
  for (int t = 0; t < T.count(); ++t) {
    if (!S.has_point(t)) continue;
    seen.clear();
    for (const Observation* o = T.begin(t); o != T.end(t); ++o)
      if (usable(o->frame)) seen.push_back(o->frame);
    for (std::size_t i = 0; i < seen.size(); ++i)
      for (std::size_t j = i + 1; j < seen.size(); ++j) {
        ++common[static_cast<std::size_t>(seen[i] * N + seen[j])];
        ++common[static_cast<std::size_t>(seen[j] * N + seen[i])];
      }
  }
  std::vector<std::uint8_t> chosen(static_cast<std::size_t>(N * N), 0);
  for (int a = 0; a < N; ++a) {
    if (!usable(a)) continue;
    for (int k = 0; k < cfg_.dense_partners; ++k) {
      int best = -1, best_n = 0;
      for (int b = 0; b < N; ++b) {
        if (b == a || !usable(b) || chosen[static_cast<std::size_t>(std::min(a, b) * N + std::max(a, b))]) continue;
        // Parallax at the scene: angle between the two optical axes is a fair proxy for rings.
        Vec3 za = S.camera(a).R.row(2).transpose(), zb = S.camera(b).R.row(2).transpose();
        double ang = angle_between_deg(za, zb);
        if (ang < cfg_.dense_min_deg || ang > cfg_.dense_max_deg) continue;
        int n = common[static_cast<std::size_t>(a * N + b)];
        if (n > best_n) best_n = n, best = b;
      }
      if (best < 0 || best_n < 20) break;
      chosen[static_cast<std::size_t>(std::min(a, best) * N + std::max(a, best))] = 1;
      todo_.emplace_back(a, best);
    }
  }
}

}  // namespace magpie::model
