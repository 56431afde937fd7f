#include "firmware/model_job.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <string>

#include "algo/pointcloud/ply_io.hpp"
#include "firmware/firmware.hpp"
#include "firmware/object_library.hpp"

namespace magpie::fw {

// ---- frame store ----------------------------------------------------------------------------
Status FrameStore::reset(Arena& arena, int width, int height, int capacity, int keep) {
  count_ = 0;
  if (width <= 0 || height <= 0 || capacity <= 0 || keep < 0)
    return Error::make(Err::bad_argument, "frame store %dx%d x %d (keep %d)", width, height, capacity, keep);
  w_ = width;
  h_ = height;
  capacity_ = capacity;
  every_ = keep == 0 || keep >= capacity ? 1 : (capacity + keep - 1) / keep;
  kept_slots_ = (capacity + every_ - 1) / every_;
  const int slots = kept_slots_ + (every_ > 1 ? kPassSlots : 0);
  auto g = arena.alloc_array<std::uint8_t>(static_cast<std::size_t>(w_) * h_ * slots);
  if (!g) return g.error();
  const std::size_t cw = static_cast<std::size_t>(w_ / kColourDiv), ch = static_cast<std::size_t>(h_ / kColourDiv);
  auto c = arena.alloc_array<std::uint8_t>(cw * ch * 3 * static_cast<std::size_t>(slots));
  if (!c) return c.error();
  auto o = arena.alloc_array<std::int32_t>(static_cast<std::size_t>(slots));
  if (!o) return o.error();
  gray_ = *g;
  colour_ = *c;
  owner_ = *o;
  std::fill(owner_.begin(), owner_.end(), -1);
  return ok_status();
}

int FrameStore::slot_of(int index) const {
  return index % every_ == 0 ? index / every_ : kept_slots_ + index % kPassSlots;
}

bool FrameStore::can_add(int tracked) const {
  if (count_ >= capacity_) return false;
  const int prev = owner_[static_cast<std::size_t>(slot_of(count_))];
  return prev < 0 || prev < tracked;
}

Status FrameStore::add(const std::uint8_t* rgb, int width, int height, int tracked) {
  if (rgb == nullptr || width != w_ || height != h_)
    return Error::make(Err::bad_argument, "frame %dx%d, the store holds %dx%d", width, height, w_, h_);
  if (count_ >= capacity_) return Error::make(Err::pool_exhausted, "frame store full (%d frames)", capacity_);
  const int slot = slot_of(count_);
  const int prev = owner_[static_cast<std::size_t>(slot)];
  if (!can_add(tracked))
    return Error::make(Err::busy, "frame store: frame %d not yet tracked (tracking %d frames behind)", prev, count_ - tracked);
  try {
    // Views of the arena: cvtColor and resize write into them without allocating.
    cv::Mat src(h_, w_, CV_8UC3, const_cast<std::uint8_t*>(rgb));
    cv::Mat gray(h_, w_, CV_8UC1, gray_.data() + static_cast<std::size_t>(slot) * w_ * h_);
    cv::cvtColor(src, gray, cv::COLOR_RGB2GRAY);
    const int cw = w_ / kColourDiv, ch = h_ / kColourDiv;
    cv::Mat colour(ch, cw, CV_8UC3, colour_.data() + static_cast<std::size_t>(slot) * cw * ch * 3);
    cv::resize(src, colour, colour.size(), 0, 0, cv::INTER_AREA);
  } catch (const cv::Exception& e) {
    return Error::make(Err::internal, "frame %d: %s", count_, e.what());
  }
  owner_[static_cast<std::size_t>(slot)] = count_;
  ++count_;
  return ok_status();
}

Result<model::Frame> FrameStore::load(int index) const {
  if (index < 0 || index >= count_) return Error::make(Err::out_of_range, "frame %d of %d stored", index, count_);
  const int slot = slot_of(index);
  if (owner_[static_cast<std::size_t>(slot)] != index)
    return Error::make(Err::not_found, "frame %d no longer stored (every %d-th frame is kept)", index, every_);
  const int cw = w_ / kColourDiv, ch = h_ / kColourDiv;
  model::Frame f;
  f.gray = cv::Mat(h_, w_, CV_8UC1, const_cast<std::uint8_t*>(gray_.data()) + static_cast<std::size_t>(slot) * w_ * h_);
  f.rgb = cv::Mat(ch, cw, CV_8UC3, const_cast<std::uint8_t*>(colour_.data()) + static_cast<std::size_t>(slot) * cw * ch * 3);
  return f;
}

// ---- job ------------------------------------------------------------------------------------
model::ModelConfig streaming_model_config(const ModelingConfig& cfg) {
  model::ModelConfig mc;
  mc.K = cfg.K;
  mc.poses = cfg.poses;
  mc.tracker.sequential = true;  // the arm's capture is a stream: KLT between consecutive frames
  mc.tracker.max_features = cfg.max_features;
  // LK window: the cost goes with its area. Soup can, 134 views, arm priors: 21 px tracking
  // 8.4 s CPU, 0.81 / 1.43 mm; 15 px 6.5 s, 0.65 / 1.26 mm; 11 px 4.2 s, 0.59 / 1.09 mm (a small
  // window holds on to corners near the silhouette, where a large one sees the background
  // move: dense points 53k -> 100k). With given poses (the emulator's mission) 21 px stays: at
  // 11 px the potted-meat mission planned one grasp, whose wrist touched the desk.
  // Not taken (134 views, side by side): 2 pyramid levels instead of 3 tracked the soup can 6 %
  // faster at 0.55 / 1.04 mm, but covered the built-in box 72.8 -> 71.6 % and the apple
  // 49.4 -> 48.5 %; a 9 px window with them (and BA tolerance 1e-4) took 15-30 % off the job
  // and covered the box 69.8 %, the apple 47.9 %.
  mc.tracker.klt_window = cfg.poses == model::PoseMode::prior ? 11 : 21;
  // Bundle adjustments with arm priors stop when the cost falls by less than 1e-4 (1e-5
  // offline): the priors hold the gauge, so the last iterations only polish. 134 views: SfM
  // soup can 0.30-0.33 -> 0.19 s, cracker box 0.64 -> 0.21, apple 0.28 -> 0.17, same accuracy
  // and coverage (soup 0.59 / 1.12 mm, cracker box 0.62 / 0.93, apple 0.46 / 1.16).
  if (cfg.poses == model::PoseMode::prior) mc.sfm.ba_rel_tolerance = 1e-4;
  mc.dense_enabled = cfg.dense;
  // Every 3rd pixel of a dense triangle, not every 2nd: points 1.6 mm apart at 0.3 m instead
  // of 1.1, where coverage is judged within 5 mm. 134 views, corners projected: the cracker box
  // stays under the 200k-point capacity (83.6 % covered, 78.3 % at stride 2, capped) and the
  // dense stage takes 0.2-1.3 s instead of 0.45-1.6 (accuracy unchanged, banana normals
  // 17.0 -> 14.2 degrees).
  mc.dense.stride = 3;
  // Long triangles (up to 100 px, 6.5 cm) where the neighbourhood is flat within 2 mm: a
  // smooth face has few corners. 134 views: built-in box coverage 75.8 -> 83.1 %.
  // Not taken: 3 neighbours required (the same as 2); edges up to 140 px / 9 cm: mustard
  // 78.2, banana normals 14.6. A texture floor of 2 grey levels instead of 3 covers 0.1-1.8
  // points more (apple 54.2, banana 68.1, mustard 78.8) with p90 up to 0.07 mm worse.
  mc.dense.flat_edge_px = 100;
  mc.dense.flat_edge_m = 0.065;
  mc.dense.flat_tol_m = 0.002;
  // Not taken (134 views, re-measured on all ten objects against 2 mm; the stream's results
  // move by up to 1.5 points between runs, banana 66.4-67.9): 3 mm covers the mustard bottle
  // 78.0 -> 80.1 % (no margin), banana 67.9 -> 69.7 (p90 2.07 -> 2.20 mm, normals 14.2 -> 14.5),
  // apple 52.8, drill 69.9, built-in box 83.6, but the potted meat 97.4 -> 94.8; 2.5 mm: mustard
  // 78.7, banana 68.7, the rest within 1 point. Neither passes the mustard with margin.
  // Not taken either: the NCC threshold scaled by the camera noise (DenseParams::noise_grey
  // 1.4, the emulator's 2 grey levels per channel in grey) with a texture floor of 2: mustard
  // 78.0 -> 82.2 %, apple 52.4 -> 61.7, banana 67.9 -> 72.0 (p90 2.07 -> 2.28 mm), drill 68.5
  // -> 72.2, built-in box 83.1 -> 90.3, cracker box 89.4 -> 92.3 (fills its 200k points), the
  // rest +0-4.7, accuracy within 0.21 mm, but the untextured built-in box is then modelled
  // (its shading passes as texture: honest failure lost). Counting only what a window's
  // linear ramp leaves as texture refuses the plain box again (1164 points on it, 2000 needed)
  // but covers less than the fixed 0.85 (apple 46.6 %, mustard 74.7): the gain was shading.
  // Plain pixels of a triangle whose textured pixels matched (at least 4 with texture, 60 % of
  // them passing) are filled on the triangle's plane. 134 views, side by side with it off:
  // mustard 78.0 -> 84.1 % (p90 0.99 -> 1.17 mm), banana 67.9 -> 72.4 (p90 2.07 -> 2.37, normals
  // 14.2 -> 14.3), apple 52.4 -> 57.8, drill 68.5 -> 70.5, cracker box 89.4 -> 94.7 (fills its
  // 200k points; after the last frame 0.99-1.01 s against 1.06-1.11 off, on a loaded machine),
  // built-in box 83.1 -> 90.6, the rest +1.5-3.9; the plain box is still refused (32 points on
  // it). 40 %: mustard 85.1, banana 74.0 but p90 2.63, normals 14.7; 80 %: mustard 82.5, apple
  // 55.1. Every 2nd plain pixel only (vouch_every 2): apple 56.3, the cracker box still full.
  mc.dense.vouch_share = 0.6;
  // One textured pixel that matched is word enough (with the births in the object's region
  // below). The lower sides' triangles are dark: on the apple 81 % of the pixels between 40 and
  // 60 % of its height are too plain to match, so few triangles there had 4 textured pixels.
  // 134 views, side by side with 4: apple 69.7 -> 74.3 % (0.60 / 1.42 -> 0.61 / 1.45 mm),
  // banana 85.2 -> 86.4 (0.89 / 2.55 -> 0.90 / 2.64, normals 14.0 -> 14.3 deg), drill 70.9 ->
  // 71.9, mustard 85.2 -> 86.2, can 92.7 -> 93.8, cracker box 93.8 -> 93.2, the rest within 0.4
  // points, p90 up to 0.12 mm worse (soup can 1.50 -> 1.62); the plain box still refused (42
  // points on it); dense stage CPU the same within noise (apple 0.15-0.19 s, mustard 0.25-0.30).
  // 2: apple 72.6, drill 71.5. Not taken: Delaunay edges up to 4 cm (max_edge_m) instead of 3:
  // apple 74.3, drill 73.7, but banana p90 2.86 mm, normals 15.1; 3.5 cm: banana normals 14.9.
  mc.dense.vouch_min = 1;
  // Corner births inside the object's image region (8 cm about the given position, seen from
  // each frame's prior pose) before any outside it, at the same quality level. The diagnosis
  // (bench_model_rendered --diagnose) showed the lower parts lost at the corners: on the apple
  // 88 % of a frame's 1500 features lay on the desk and room, 5 a frame on its lower fifth, and
  // the few SfM points there left Delaunay triangles over 6.5 cm long (rejected). 134 views,
  // side by side with it off (coverage %, median / p90 mm; deterministic, the same in 3 runs):
  // banana 72.4 -> 85.2 (0.73 / 2.37 -> 0.89 / 2.55, normals 14.3 -> 14.0 deg), apple 57.8 ->
  // 69.7 (0.48 / 1.30 -> 0.60 / 1.42), drill 70.5 -> 70.9, mustard 84.1 -> 85.2, built-in box
  // 90.6 -> 92.0, can 92.0 -> 92.7, cracker box 94.7 -> 93.8, bottle 98.8 -> 98.3, soup can 92.9
  // and potted meat 97.4 the same, medians 0.01-0.16 mm worse; the plain box still refused (42
  // points on it); the same features per frame, so the same tracking work (job CPU within the
  // loaded machine's noise). Inside the region at half the quality level (0.0015): apple 68.0,
  // drill 76.7, but banana normals 15.5. Measured with an earlier ranking (the region's corners
  // by their share of its own best): 10 cm: banana 90.1 (normals 14.8), apple 62.5, drill 72.2;
  // 12 cm: banana 82.1, apple 60.3, drill 73.6; 8 cm at 0.0005: drill p90 13.3 mm.
  mc.birth_roi_m = 0.08;
  mc.tracker.roi_quality = mc.tracker.quality;
  // New corners on keyframes only (every 3rd frame of 134: those the frame store keeps, which
  // get descriptors, are adjusted and are paired for the dense stage); the frames between
  // them only carry their tracks on. Corners born between keyframes mostly died within a frame
  // or two (on the desk's wood grain), and those that lived took the slots of the next
  // keyframe's births, which the object's region gets first. 134 views, side by side with
  // TrackerParams' 0.5 (a refill whenever half of max_features was lost: nearly every frame),
  // job CPU s medians of 3 interleaved runs on a loaded machine, coverage %, median / p90 mm:
  // cracker box 4.29 -> 3.01 s (93.2 -> 92.7 %, 0.60 / 1.00 -> 0.60 / 0.98), soup can 4.28 ->
  // 3.16 (92.9, 0.64 / 1.62 -> 0.66 / 1.42), mustard 4.77 -> 2.99 (86.2 -> 88.0, 0.43 / 1.10 ->
  // 0.52 / 1.24), potted meat 4.21 -> 2.71 (97.4, 0.64 / 1.34 -> 0.62 / 1.17), banana 5.63 -> 3.39
  // (86.4 -> 88.0, 0.90 / 2.64 -> 0.80 / 2.57, normals 14.3 -> 12.9 deg), apple 5.53 -> 3.32
  // (74.3 -> 76.7, 0.61 / 1.45 -> 0.51 / 1.37), drill 3.40 -> 2.26 (71.9 -> 73.3), built-in box
  // 4.51 -> 2.42 (92.1 -> 89.8), can 3.14 -> 1.51 (93.8 -> 89.2), bottle 5.33 -> 2.05 (98.7 ->
  // 98.6); after the last frame the same or less (cracker box 0.75 -> 0.72 s); the plain box
  // still refused. The worst slice ran later on the mustard bottle (9.8-13.8 ms against
  // 6.7-7.4, in tracking). Not taken: 0.7 (apple 68.5 %, mustard 6.3 s), 0.8 (apple 70.7 %,
  // banana 6.1 s); with RANSAC units of 200 (epipolar_unit_iterations) mustard 85.8 %.
  mc.tracker.nonkey_birth_lost = 1;
  // With it, profiled on the banana (134 views): tracking 57 % of the job's CPU (LK 31, new
  // corners' sub-pixel 11, corner response 3), keyframe descriptor matching 36-44 % (its
  // fundamental-matrix RANSAC 27, Hamming distances 16), SfM 5, dense 4. Not taken for that
  // matching (one run each, side by side; MatchParams, env BENCH_MATCH_RANSAC_*): plain RANSAC
  // (FM_RANSAC) instead of USAC_FAST, job CPU mustard 2.97 -> 5.14 s, banana 3.23 -> 5.50,
  // apple 3.17 -> 5.64 and covered 76.7 -> 64.8 %; 100 hypotheses a unit instead of 200: 3-7 %
  // less CPU, apple 70.9 %, banana 86.0, mustard 86.8.
  // The per-frame tracking RANSAC in units of 200 hypotheses (EpipolarRansac), so no slice runs
  // a whole 1000-hypothesis fit: with keyframe-only corners more bad tracks reach it and the
  // mustard bottle's worst slice ran 8.3-13.8 ms past its 3 ms deadline, in tracking, a control
  // tick lost. 134 views, side by side with 1000 (one unit): worst late slice over all ten
  // objects 8.3 -> 2.9 ms (mustard; the rest 1.1-2.7), mustard 0.52 / 1.24 -> 0.49 / 1.15 mm
  // and points over 10 mm off the true surface 1299 -> 16, covered 88.0 -> 85.8 %; built-in
  // bottle 0.61 / 1.08 -> 0.58 / 1.05 mm; the other eight objects the same models (their fits
  // end within 200 hypotheses).
  mc.tracker.epipolar_unit_iterations = 200;
  // Patch expansion after the refit (algo/model/expand.hpp): the model grows from its fitted
  // points into the surface the kept views see but no dense triangle reached (the apple's
  // lower half, where KLT tracks die within 1.5 frames). 134 views, seed 1, side by side with
  // it off (coverage %, median / p90 mm): apple 76.7 -> 84.7 (0.51 / 1.37 -> 0.52 / 1.42), drill
  // 73.3 -> 81.4 (0.41 / 1.01 -> 0.42 / 1.06), banana 88.0 -> 95.8 (0.80 / 2.57 -> 0.84 / 2.91,
  // normals 12.9 -> 13.8 deg), mustard 85.8 -> 89.2, built-in box 89.8 -> 94.4, can 89.2 ->
  // 96.5, bottle 98.6 -> 99.9, the rest within 0.2 points; 12-84 ms of CPU. Seed 2: apple 69.9 ->
  // 77.7, drill 70.3 -> 80.0, but the banana's p90 2.51 -> 3.32 mm (over 3). Not taken: 3 views
  // to agree (banana p90 at seed 2 2.99, drill 80.0 -> 79.97 at seed 1), one plain step (apple
  // 80.3, drill 79.8), 8 directions (banana p90 3.47), 2 mm steps (banana 4.32).
  mc.expand.enabled = true;
  // Seeds verified where they stand, weak (unfitted) ones too, the unverified ones dropped, the
  // windows judged about their shading plane, and 4 plain steps instead of 2
  // (ExpandParams::verify_seeds, weak_seeds, drop_unverified, detrend): on the banana at seed 2
  // 357 of the 552 expanded points over 3 mm off had grown from dense points already over 3 mm
  // off, and a smooth shading ramp passed NCC at depths 5-10 mm off. 134 views, seed 2, side
  // by side with the expansion as it was (coverage %, p90 mm): banana 92.5 -> 91.5 (3.32 ->
  // 2.32), apple 77.7 -> 84.4, drill 80.0 -> 80.4. Not taken: the plain test in 8 views with
  // half of them agreeing, for candidates too (banana 2.45, drill 80.0); every view agreeing for
  // candidates too (drill 78.5); 2 plain steps and no weak seeds: banana 2.64 but apple 76.5,
  // drill 76.8; weak seeds judged without the shading plane: banana 4.07, drill 80.0.
  mc.expand.detrend = true;
  mc.expand.verify_seeds = true;
  mc.expand.weak_seeds = true;
  mc.expand.drop_unverified = true;
  mc.expand.plain_generations = 4;
  // After the expansion, visibility consistency (model/visibility_filter.hpp): each kept view
  // renders the model's points that face it into a depth buffer of 4-pixel cells, and a point
  // that more than half of the views testing it see over 2.5 mm behind (inside the surface the
  // other points make) or in front of its cell's mean depth leaves the model; at most a
  // million point-views (views taken evenly beyond that). The banana at 60 views, side by side
  // with it off (bench_model_rendered; median / p90 mm, coverage %): seed 1 0.96 / 3.62 ->
  // 0.85 / 2.74, 95.3 -> 93.9; seed 2 1.12 / 3.32 -> 1.03 / 2.59, 89.3 -> 89.0. See the README
  // for the other objects. Missions, with the normal pass on and the approach opening of the
  // planner: YCB at seed 1 4 of 7 done against 6 (the soup can planned on the filtered model
  // is dropped as it leaves the desk, error 11; the apple gets no grasp, error 15: no
  // collision-free candidate reachable); before those (normal pass off) 6 of 7 and the default
  // box 24 of 24. Off until the soup can's and the apple's grasps hold with it;
  // BENCH_VIS=1 measures it.
  mc.visibility.enabled = false;
  mc.visibility.tol_m = 0.0025;
  mc.visibility.max_point_views = 1000000;
  // Last, every normal is fitted again over the finished model: the least-spread axis of
  // the points in the 3x3x3 block of 4 mm cells about the point's cell (model/normal_pass.hpp).
  // The refit before the expansion left 5341 of the banana's 13422 points at 60 views with their
  // dense triangle's normal (a chord's) and the expansion's points carry their seed's.
  // bench_model_rendered, side by side with it off: see the README (banana at 60 views,
  // median normal error 16.8 -> 10.3 degrees at seed 1, 15.9 -> 10.3 at seed 2; positions and
  // coverage unchanged, point for point).
  // Not taken, measured on the banana at 60 views (p90 mm, seed 1 / seed 2): vouched pixels
  // on curved patches through the corners' normals instead of their triangle's plane
  // (DenseParams::curve_vouched, with their normals and the curved plane test) 3.62 -> 3.51 /
  // 3.32 -> 3.38; the same with 3 plain expansion steps instead of 4: 3.23 / 3.14; the pass run
  // before the expansion too (its seeds' normals): 3.64 / 3.29.
  // Missions: with the pass and the jaws opened fully for the approach, the YCB banana (seed 1)
  // planned another best grasp (F 2.221 -> 2.118, closing axis 16 degrees down) whose lower
  // finger, 85 mm open, met the desk on the approach (error 11; the planner had checked the
  // fingers at the grasp's width plus their clearance, 2.9 mm above the desk there). The jaws now
  // open for the approach only to what the planner checked (grasp::approach_opening, with the
  // board's approach_margin against the model's surface error): see the README (the mission).
  mc.normals.enabled = true;
  // An untextured object is no texture, however many points it leaves: of the points standing
  // on the desk at the object after segmentation, at least 12 % must show texture in two
  // directions in their most frontal view (model/object_texture.hpp). bench_model_rendered,
  // seeds 1 and 2, 60 and 134 views: the ten objects 22.2-81.5 % (apple 22.2-25.7, banana
  // 22.6-23.8, cracker box 49.5-50.8, the rest 50.1-81.5); the built-in plain box 4.5-6.2 %
  // at 24 and 60 views (it was modelled at 60, 2297 points, most in a sheet over its top), at
  // 134 views 17-55 points (refused by their count).
  mc.min_texture_share = 0.12;
  mc.max_points = cfg.max_points;
  mc.crop = cfg.segment;
  mc.crop_centre = cfg.object;
  mc.crop_radius = cfg.segment_radius;
  mc.segment.up = Vec3::UnitZ();  // the world frame of the arm priors has z up
  mc.streaming = true;
  mc.max_frames = cfg.max_frames;
  mc.given_R.reserve(static_cast<std::size_t>(cfg.max_frames));
  mc.given_t.reserve(static_cast<std::size_t>(cfg.max_frames));
  return mc;
}

Status ModelingJob::start(const ModelingConfig& cfg) {
  job_.reset();
  state_ = StepState::running;
  error_ = Error{};
  auto a = memory_.arena("modeling");
  if (!a) return a.error();
  arena_ = *a;
  arena_->reset();
  MAGPIE_TRY(frames_.reset(*arena_, cfg.width, cfg.height, cfg.max_frames, cfg.keep_frames));
  job_.emplace(frames_, *arena_, streaming_model_config(cfg));
  return ok_status();
}

Status ModelingJob::add_frame(const std::uint8_t* rgb, int width, int height, const Mat3& R, const Vec3& t) {
  if (!job_) return Error::make(Err::busy, "model: no capture started");
  if (!job_->capture_open()) return Error::make(Err::busy, "model: capture already finished");
  MAGPIE_TRY(frames_.add(rgb, width, height, job_->summary().frames));
  return job_->add_pose(R, t);
}

Status ModelingJob::finish_capture() {
  if (!job_) return Error::make(Err::busy, "model: no capture started");
  job_->end_capture();
  return ok_status();
}

std::span<const pc::OrientedPoint> ModelingJob::points() const {
  if (!job_ || state_ != StepState::done) return {};
  return job_->points();
}

StepState ModelingJob::run(const Budget& budget) {
  if (!job_) return StepState::failed;
  if (state_ != StepState::running) return state_;
  state_ = job_->step(budget);
  if (state_ == StepState::failed) error_ = job_->error();
  return state_;
}

bool ModelingJob::step(std::uint32_t budget_us, const hal::Clock& clock) {
  const auto now = [](const void* c) { return static_cast<const hal::Clock*>(c)->stopwatch_us(); };
  const Budget b{now, &clock, clock.stopwatch_us() + budget_us};
  return run(b) != StepState::running;
}

// ---- console --------------------------------------------------------------------------------

namespace {

Status cmd_model(void* ctx, const Args& a, Reply& out, Pending&) {
  Firmware& fw = *static_cast<Firmware*>(ctx);
  ModelingJob& job = fw.modeling();
  if (a.n == 1 && a[0] == "status") {
    const model::ModelJob* m = job.model();
    if (!m) {
      out.summary("model stage=idle frames=0 registered=0 points=0 arena_hw=0");
      return {};
    }
    const model::ModelSummary& s = m->summary();
    const char* stage = m->capture_open() ? "capture" : model::stage_name(m->stage());
    out.summary("model stage=%s frames=%d registered=%d points=%ld sparse=%d arena_hw=%zu arena_cap=%zu late_max_us=%.0f",
                stage, job.frames(), s.registered, s.dense_points, s.sparse_points, job.arena_high_water(),
                job.arena_capacity(), s.max_late_us);
    if (job.failed()) out.line("error %s", job.error().text);
    return {};
  }
  if (a.n == 2 && a[0] == "export") {
    char name[128];
    MAGPIE_TRY(copy_token(a[1], name, sizeof name, "file name"));
    MAGPIE_TRY(check_export_name(name));
    if (!job.done()) return Error::make(Err::busy, "model: no finished model to export");
    // A job-context command: encoding the PLY allocates outside the arenas (as the CLI does).
    const std::string ply = pc::encode_ply(job.points(), pc::PlyFormat::binary_little_endian, true);
    MAGPIE_TRY(fw.board().storage().write_atomic(name, ply.data(), ply.size()));
    out.summary("model exported %zu points to %s (%zu bytes)", job.points().size(), name, ply.size());
    return {};
  }
  return Error::make(Err::bad_argument, "usage: model status | model export FILE.ply");
}

constexpr Command kModelCommands[] = {
    {"model", "model status | model export FILE.ply",
     "modeling job: stage, frames, registered views, points, arena high-water; export the model as PLY", &cmd_model},
};

}  // namespace

std::span<const Command> model_commands() { return kModelCommands; }

}  // namespace magpie::fw
