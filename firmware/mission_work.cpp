#include "firmware/mission_work.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "algo/grasp/hand.hpp"
#include "algo/kinematics/forward.hpp"
#include "firmware/memory.hpp"

namespace magpie::fw {
namespace {

std::uint64_t stopwatch(const void* ctx) { return static_cast<const hal::Clock*>(ctx)->stopwatch_us(); }

constexpr std::uint64_t kFrameRetryUs = 500000;  // a viewpoint's frame is tried again for this long [us]
constexpr double kCropRadius = 0.14;   // points kept within this of the given position (xy) [m]
constexpr double kCropAbove = 0.012;   // and this far above the desk top (desk points are noisy) [m]
constexpr double kMaxObjectHeight = 0.40;  // above the desk top: the standing-parts grid's height [m]
constexpr int kMinObjectPoints = 200;
// The planner's desk closes the columns under voxels of at least this many points only
// (VoxelParams::min_closing_points): default box, seeds 1-24, no grasp on 2 without it.
constexpr int kMinClosingPoints = 4;
constexpr double kSweepStepRad = 0.03;  // largest joint step between the hand poses checked on a move
// The tug of the person taking the object before the jaws open (the robot has no wrist force
// sensor and opens after a fixed time): planned grasps must hold the weight plus this pull
// along the base's forward axis (the base faces the person at handover). The emulator's
// default person pulls 5 N; without it a top-edge grasp of the cracker box (centre of mass
// 84 mm below an axis across the robot's view) was planned and slipped as the person reached.
constexpr double kHandoverPullN = 5.0;
constexpr double kStandoffMargin = 0.04;  // footprint to nearest obstacle at the standoff [m]
constexpr double kMaxStandoffDistance = 1.2;  // base centre to the object [m]
// The far standoff's bearing from the object lies within this of the opposite of the near
// one's, so the two legs together see every side.
constexpr double kFarSpreadDeg = 70;
// The far leg's arm reaches over the desk from further away: lower rings swing the wrist and
// fingers down into the desk between viewpoints.
constexpr std::array<double, 3> kFarLegElevationsDeg{35, 50, 65};
// The near leg's viewpoints per ring (capture_plan.hpp): 260 degrees in 8 degree steps.
constexpr int kNearLegPerRing = 33;

Pose3 camera_world_of(hal::Board& b, const JointVector& q, const Pose2& base) {
  const hal::BoardDesc& d = b.desc();
  return capture::arm_base_pose(d.arm, base) * kin::flange_pose(d.arm, q) * capture::camera_mount(d.camera);
}

}  // namespace

// ---- requests -------------------------------------------------------------------------------
void MissionWork::begin_mission() {
  parts_.reset();
  plan_.reset();
  hit_ = nullptr;
  stored_ = nullptr;
  hit_similarity_ = 0;
  ngrasps_ = 0;
  plan_mass_ = 0;
  planned_mass_ = 0;
  points_ = {};
  views_ = capture::CapturePlan{};
  frames_ = 0;
  frame_budget_ = 0;
  legs_ = 1;
  leg_ = 0;
  went_far_ = false;
  far_route_ = nav::Route{};
  look_ = Appearance{};
  camera_failures_ = 0;
  retrying_ = false;
}

void MissionWork::request(Kind k) {
  kind_ = k;
  done_ = false;
  result_ = Status();
  detail_[0] = '\0';
  plan_started_ = false;
}

Result<Arena*> MissionWork::arena(const char* name) { return memory_.arena(name); }

double MissionWork::progress() const {
  if (kind_ == Kind::model && modeling_.model()) return modeling_.model()->progress();
  return done_ ? 1.0 : 0.0;
}

bool MissionWork::step(std::uint32_t budget_us, const hal::Clock& clock) {
  Budget b{&stopwatch, &clock, clock.stopwatch_us() + budget_us};
  StepState s = StepState::done;
  Status st;
  switch (kind_) {
    case Kind::none: break;
    case Kind::prepare: st = do_prepare(); break;
    case Kind::capture_plan: st = do_capture_plan(); break;
    case Kind::capture_frame: s = do_capture_frame(b); break;
    case Kind::track: s = do_track(b); break;
    case Kind::model: s = do_model(b); break;
    case Kind::plan: s = do_plan(b); break;
    case Kind::load_library: st = do_load_library(); break;
    case Kind::motions: st = do_motions(); break;
    case Kind::store: st = do_store(); break;
  }
  if (s == StepState::running) return false;
  if (!st.ok()) result_ = st;
  done_ = true;
  return true;
}

// ---- prepare: the site, the library, the standoff -------------------------------------------
Status MissionWork::do_prepare() {
  auto text = board_.storage().read(kSiteFile);
  if (!text)
    return Error::make(Err::not_found, "site map: %s (the robot is given the map; none in storage)", text.error().text);
  auto site = parse_site(*text);
  if (!site) return site.error();
  site_ = *site;
  if (Status s = library_.load(board_.storage()); !s) {
    // An unreadable library costs the reuse, not the mission.
    std::snprintf(detail_, sizeof detail_, "library: %.140s", s.message());
  }
  // The near standoff: nearest spot facing the object whose footprint clears every obstacle,
  // towards where the robot is now; then one on the far side, if the map leaves room there.
  const Pose2 now = board_.wheels().odometry().pose;
  const double toward = std::atan2(now.y - object_.y(), now.x - object_.x());
  auto near = find_standoff(toward, 90);
  if (!near) return Error::make(Err::infeasible, "no standoff pose within 1.2 m of the object clears the obstacles");
  standoffs_[0] = *near;
  legs_ = 1;
  if (auto far = find_standoff(toward + kPi, kFarSpreadDeg)) {
    auto route = route_between(standoffs_[0], *far);
    if (route) {
      standoffs_[1] = *far;
      far_route_ = *route;
      legs_ = 2;
    } else {
      std::snprintf(detail_ + std::strlen(detail_), sizeof detail_ - std::strlen(detail_), "%sfar side: %.100s",
                    detail_[0] ? " " : "", route.error().text);
    }
  }
  if (manip_ref_ == 0) manip_ref_ = grasp::reference_manipulability(board_.desc().arm);
  std::snprintf(detail_ + std::strlen(detail_), sizeof detail_ - std::strlen(detail_),
                "%sstandoff=%.3f,%.3f,%.3f far=%s library=%d", detail_[0] ? " " : "", standoffs_[0].x, standoffs_[0].y,
                standoffs_[0].yaw, legs_ > 1 ? "yes" : "none", library_.count());
  if (legs_ > 1)
    std::snprintf(detail_ + std::strlen(detail_), sizeof detail_ - std::strlen(detail_),
                  " far_standoff=%.3f,%.3f,%.3f route=%d waypoints %.2fm", standoffs_[1].x, standoffs_[1].y,
                  standoffs_[1].yaw, far_route_.count, far_route_.length);
  return {};
}

Result<nav::Route> MissionWork::route_between(const Pose2& from, const Pose2& to) {
  nav::RouteParams rp;
  rp.robot_radius = board_.desc().base.radius;
  rp.margin = kStandoffMargin;
  const Vec2 a(from.x, from.y), b(to.x, to.y);
  auto a_job = arena("job");
  if (!a_job) return a_job.error();
  (*a_job)->reset();
  auto cells = (*a_job)->alloc_array<nav::RouteCell>(nav::route_cells(a, b, rp));
  if (!cells) return cells.error();
  return nav::plan_route(site_.map, a, b, rp, *cells);
}

// Nearest pose facing the object, on circles of growing radius around it, at bearings within
// spread_deg of `toward` (nearest bearing first), whose footprint clears every obstacle.
std::optional<Pose2> MissionWork::find_standoff(double toward, double spread_deg) const {
  const double radius = board_.desc().base.radius;
  const int steps = static_cast<int>(spread_deg / 5.0);
  for (double d = 0.35; d <= kMaxStandoffDistance; d += 0.01) {
    for (int k = 0; k <= 2 * steps; ++k) {
      const double a = toward + deg2rad(5.0 * ((k + 1) / 2) * (k % 2 ? 1 : -1));
      const Vec2 p = object_.head<2>() + d * Vec2(std::cos(a), std::sin(a));
      if (site_.map.clearance(p) >= radius + kStandoffMargin)
        return Pose2{p.x(), p.y(), std::atan2(object_.y() - p.y(), object_.x() - p.x())};
    }
  }
  return std::nullopt;
}

capture::CaptureParams mission_capture_params(const hal::BoardDesc& d, int leg) {
  capture::CaptureParams cp;
  cp.tip_reach = d.gripper.flange_to_tip;
  cp.tip_half_span = 0.5 * d.gripper.max_opening + d.gripper.finger_thickness;
  if (leg > 0) {
    // The far half only, at the near leg's spacing: the sides are seen.
    cp.half_arc_deg = 70;
    cp.per_ring = kFarLegViews / 3;
    cp.elevations_deg = kFarLegElevationsDeg;
    cp.max_views = kFarLegViews;
  } else {
    cp.per_ring = kNearLegPerRing;
    cp.max_views = capture::kMaxViewpoints;
  }
  return cp;
}

Status MissionWork::do_capture_plan() {
  const hal::BoardDesc& d = board_.desc();
  const Pose2 base = board_.wheels().odometry().pose;
  capture::CaptureParams cp = mission_capture_params(d, leg_);
  if (leg_ > 0) cp.max_views = std::min(cp.max_views, frame_budget_ - frames_);
  auto plan = capture::plan_capture(d.arm, d.camera, base, object_, site_.desk.height, d.arm_home, cp);
  if (!plan) {
    if (leg_ == 0) return plan.error();
    // The near leg's frames still make a model; the far one only completes it.
    views_ = capture::CapturePlan{};
    std::snprintf(detail_, sizeof detail_, "far leg skipped: %.120s", plan.error().text);
    return {};
  }
  views_ = *plan;
  if (leg_ > 0) {
    std::snprintf(detail_, sizeof detail_, "leg=%d views=%d unreachable=%d near_desk=%d desk_on_the_way=%d", leg_,
                  views_.count, views_.rejected_unreachable, views_.rejected_desk, views_.rejected_path);
    return {};
  }
  // The firmware's streaming modeling job takes every leg's frames (it resets the modeling
  // arena: its frame slots first, then the model).
  parts_.reset();
  ModelingConfig mc;
  mc.K = model::Intrinsics{d.camera.fx, d.camera.fy, d.camera.cx, d.camera.cy};
  mc.width = d.camera.width;
  mc.height = d.camera.height;
  frame_budget_ = views_.count + (legs_ > 1 ? kFarLegViews : 0);
  mc.max_frames = frame_budget_;
  mc.poses = d.refine_camera_poses ? model::PoseMode::prior : model::PoseMode::known;
  // The desk plane and the object on it, then the normal refit and the layer check over the
  // merged points (crop_points below still trims).
  mc.segment = true;
  mc.object = object_;
  mc.segment_radius = kCropRadius;
  if (Status r = modeling_.start(mc); !r) return r;
  std::snprintf(detail_, sizeof detail_, "leg=0 views=%d unreachable=%d near_desk=%d desk_on_the_way=%d", views_.count,
                views_.rejected_unreachable, views_.rejected_desk, views_.rejected_path);
  return {};
}

StepState MissionWork::do_capture_frame(const Budget& b) {
  if (frames_ >= frame_budget_ || frames_ >= kMaxMissionFrames) {
    result_ = Error::make(Err::internal, "capture: frame slots full (%d frames)", frames_);
    return StepState::failed;
  }
  if (!modeling_.ready_for_frame()) {
    // Tracking is behind (its pass-through slots all hold frames not yet tracked): catch up.
    if (modeling_.run(b) == StepState::failed) return modeling_failed();
    return StepState::running;
  }
  if (Status s = take_frame(); !s) {
    // A dropped frame, or none exposed yet since the arm stopped, is tried again on the next
    // ticks for kFrameRetryUs (a camera at 30 fps delivers about 15 in that time); a frame that
    // came but is unusable (blank, wrong size) is not.
    const bool transient = s.code() == Err::hardware || s.code() == Err::busy;
    const std::uint64_t now = board_.clock().now_us();
    if (transient && !retrying_) retrying_ = true, retry_since_us_ = now;
    if (transient && now - retry_since_us_ < kFrameRetryUs) return StepState::running;
    retrying_ = false;
    result_ = transient ? Error::make(s.code(), "no frame in %.1f s at viewpoint %d, %d camera failures, the last %.100s",
                                      static_cast<double>(now - retry_since_us_) * 1e-6, frames_ + 1, camera_failures_,
                                      s.message())
                        : s;
    return StepState::failed;
  }
  retrying_ = false;
  return StepState::done;
}

StepState MissionWork::do_track(const Budget& b) {
  const StepState s = modeling_.run(b);
  if (s == StepState::failed) return modeling_failed();
  const model::ModelJob* m = modeling_.model();
  return s == StepState::done || m == nullptr || m->waiting() ? StepState::done : StepState::running;
}

StepState MissionWork::modeling_failed() {
  result_ = Error::make(modeling_.error().code, "modeling: %s", modeling_.error().text);
  return StepState::failed;
}

Status MissionWork::take_frame() {
  auto f = board_.camera().capture();
  if (!f) {
    ++camera_failures_;
    return Error::make(f.error().code == Err::busy ? Err::busy : Err::hardware, "camera: %s (%s)", f.error().text,
                       board_.camera().status_text());
  }
  if (f->blank)
    return Error::make(Err::no_texture, "camera delivers blank frames (%s): nothing to model", board_.camera().status_text());
  const hal::BoardDesc& d = board_.desc();
  if (f->width != d.camera.width || f->height != d.camera.height)
    return Error::make(Err::corrupt_data, "camera: frame %dx%d, expected %dx%d", f->width, f->height, d.camera.width,
                       d.camera.height);
  const int i = frames_;
  // The pose prior is where the arm really is (measured joints), not where it was sent.
  const Pose3 cam = camera_world_of(board_, board_.arm().state().q, board_.wheels().odometry().pose);
  const Pose3 world_to_camera = cam.inverse(Eigen::Isometry);
  MAGPIE_TRY(modeling_.add_frame(f->rgb, f->width, f->height, world_to_camera.linear(), world_to_camera.translation()));
  ++frames_;
  if (i == 0) {
    // Appearance signature around the object's projection in the first view.
    const Vec3 pc = world_to_camera * object_;
    if (pc.z() > 0.05) {
      const double u = d.camera.fx * pc.x() / pc.z() + d.camera.cx, v = d.camera.fy * pc.y() / pc.z() + d.camera.cy;
      const int half = std::clamp(static_cast<int>(d.camera.fx * 0.05 / pc.z()), 8, 200);
      look_ = appearance_of(f->rgb, f->width, f->height, u, v, half);
    }
    hit_ = library_.match(object_, look_, &hit_similarity_);
    std::snprintf(detail_, sizeof detail_, "signature pixels=%d library_match=%s similarity=%.2f", look_.pixels,
                  hit_ ? hit_->id : "none", hit_similarity_);
  }
  return {};
}

// ---- model ----------------------------------------------------------------------------------
StepState MissionWork::do_model(const Budget& b) {
  if (parts_) return keep_standing_parts(b);
  if (!modeling_.started()) {
    result_ = Error::make(Err::internal, "modeling: no capture started");
    return StepState::failed;
  }
  if (modeling_.capturing()) (void)modeling_.finish_capture();  // started: cannot fail
  const StepState s = modeling_.run(b);
  if (s == StepState::running) return s;
  const model::ModelSummary& m = modeling_.model()->summary();
  std::snprintf(detail_, sizeof detail_, "frames=%d registered=%d sparse=%d dense=%ld rms_px=%.2f refit=%ld weak_layers=%ld",
                m.frames, m.registered, m.sparse_points, m.dense_points, m.rms_px, m.refine.refit, m.refine.layered);
  if (s == StepState::failed) return modeling_failed();
  if (Status c = crop_points(modeling_.points()); !c) {
    result_ = c;
    return StepState::failed;
  }
  auto a = arena("modeling");
  if (!a) {
    result_ = a.error();
    return StepState::failed;
  }
  // The site's desk top, world z up: the object stands on it.
  model::DeskFrame desk;
  desk.normal = Vec3::UnitZ();
  desk.offset = -site_.desk.height;
  desk.foot = Vec3(object_.x(), object_.y(), site_.desk.height);
  desk.radius = kCropRadius;
  desk.height = kMaxObjectHeight;
  parts_memory_.emplace(**a);
  try {
    parts_.emplace(points_, desk, model::StandingPartsParams{}, &*parts_memory_);
  } catch (const std::bad_alloc&) {
    return standing_parts_exhausted();
  }
  return StepState::running;
}

StepState MissionWork::standing_parts_exhausted() {
  result_ = Error::make(Err::pool_exhausted, "modeling: standing parts: %s", parts_memory_->last_failure());
  return StepState::failed;
}

StepState MissionWork::keep_standing_parts(const Budget& b) {
  try {
    if (parts_->step(b) == StepState::running) return StepState::running;
  } catch (const std::bad_alloc&) {
    return standing_parts_exhausted();
  }
  const std::size_t before = points_.size();
  points_ = points_.first(parts_->size());
  const std::size_t len = std::strlen(detail_);
  std::snprintf(detail_ + len, sizeof detail_ - len, " floating=%zu", before - points_.size());
  if (static_cast<int>(points_.size()) < kMinObjectPoints) {
    result_ = Error::make(Err::no_texture, "modeling: %zu points stand on the desk, need %d", points_.size(),
                          kMinObjectPoints);
    return StepState::failed;
  }
  return StepState::done;
}

Status MissionWork::crop_points(std::span<const pc::OrientedPoint> all) {
  std::size_t keep = 0;
  const double top = site_.desk.height + kCropAbove;
  auto inside = [&](const pc::OrientedPoint& p) {
    return p.z > top && std::hypot(p.x - object_.x(), p.y - object_.y()) < kCropRadius;
  };
  for (const auto& p : all) keep += inside(p) ? 1 : 0;
  auto a = arena("modeling");
  if (!a) return a.error();
  auto out = (*a)->alloc_array<pc::OrientedPoint>(std::max<std::size_t>(keep, 1));
  if (!out) return out.error();
  std::size_t n = 0;
  for (const auto& p : all)
    if (inside(p)) (*out)[n++] = p;
  points_ = out->subspan(0, n);
  points_resets_ = (*a)->resets();
  if (static_cast<int>(n) < kMinObjectPoints)
    return Error::make(Err::no_texture, "modeling: %zu points on the object (of %zu), need %d", n, all.size(),
                       kMinObjectPoints);
  return {};
}

std::span<const pc::OrientedPoint> MissionWork::model_points() {
  if (points_.empty()) return {};
  auto a = arena("modeling");
  if (!a || !(*a)->live(points_.data(), points_.size_bytes(), points_resets_)) return {};
  return points_;
}

// ---- plan -----------------------------------------------------------------------------------
StepState MissionWork::do_plan(const Budget& b) {
  if (!plan_started_) {
    plan_started_ = true;
    auto a = arena("planning");
    if (!a) {
      result_ = a.error();
      return StepState::failed;
    }
    (*a)->reset();
    const hal::BoardDesc& d = board_.desc();
    grasp::PlanRequest req;
    req.voxel.voxel = d.voxel_size;
    req.voxel.table_z = site_.desk.height;
    req.voxel.min_closing_points = kMinClosingPoints;
    req.voxel.mass = plan_mass_;
    req.voxel.density = density_;
    req.default_scene = false;
    // The planner's base poses stand in front of the desk's near (-x) edge, facing +x.
    const nav::Rect& desk = site_.desk.rect;
    req.scene.desk_edge_x = desk.center.x() - std::abs(std::cos(desk.yaw)) * desk.half.x() -
                            std::abs(std::sin(desk.yaw)) * desk.half.y();
    req.scene.floor_z = 0;
    for (std::size_t i = 0; i < site_.map.rects() && req.scene.obstacle_count < 8; ++i) {
      const nav::Rect& r = site_.map.rect(i);
      if ((r.center - desk.center).norm() < 1e-9) continue;
      req.scene.obstacles[static_cast<std::size_t>(req.scene.obstacle_count++)] = {r.center.x(), r.center.y(), r.half.norm()};
    }
    req.planner.manip_ref = manip_ref_;
    req.planner.approach_margin = d.approach_margin;
    // The hand reaches in from the near side or from above: seen from one side only, a hand
    // from the other would pass through surfaces the model does not hold; seen all round, it
    // would still reach over the object from a base on the near side of the desk.
    req.planner.seen_only = true;
    req.planner.seen_dir = seen_direction();
    req.planner.top_k = kMaxMissionGrasps;
    req.planner.pull = kHandoverPullN;
    req.planner.pull_dir = Vec2(1, 0);  // the base poses face +x (above)
    nkept_ = ngrasps_;
    std::copy(grasps_.begin(), grasps_.begin() + ngrasps_, kept_.begin());
    plan_.emplace();
    if (Status s = plan_->start(points_, req, {&d.arm, &d.gripper, &d.base}, **a); !s) {
      result_ = Error::make(s.code(), "planning: %s", s.message());
      return StepState::failed;
    }
  }
  const StepState s = plan_->step(b);
  if (s == StepState::running) return s;
  const auto& pl = plan_->planner();
  ngrasps_ = 0;
  for (const grasp::Grasp& g : pl.grasps())
    if (ngrasps_ < kMaxMissionGrasps) grasps_[static_cast<std::size_t>(ngrasps_++)] = g;
  const double mass = plan_->model().mass.mass;
  std::snprintf(detail_, sizeof detail_, "voxels=%zu candidates=%d grasps=%d best_F=%.3f pull=%.1fN weak=%d mass=%.3fkg%s",
                plan_->model().voxels.size(), pl.stats().candidates, ngrasps_, ngrasps_ ? grasps_[0].F : 0.0,
                kHandoverPullN, pl.stats().weak, mass, plan_mass_ > 0 ? " (weighed)" : " (model)");
  if (s == StepState::failed || ngrasps_ == 0) {
    result_ = Error::make(Err::infeasible, "planning: no grasp for %.3f kg (%s)", mass, pl.reason());
    if (plan_mass_ > 0 && nkept_ > 0) {  // the grasps of the plan before stay (see set_plan_mass)
      ngrasps_ = nkept_;
      std::copy(kept_.begin(), kept_.begin() + nkept_, grasps_.begin());
    }
    return StepState::failed;
  }
  planned_mass_ = mass;
  return StepState::done;
}

// ---- library --------------------------------------------------------------------------------
Status MissionWork::do_load_library() {
  if (!hit_) return Error::make(Err::internal, "no library entry matched");
  auto g = library_.load_grasps(board_.storage(), *hit_);
  if (!g) return Error::make(g.error().code, "library %s: %s", hit_->id, g.error().text);
  auto cloud = library_.load_model(board_.storage(), *hit_);
  if (!cloud) return Error::make(cloud.error().code, "library %s: %s", hit_->id, cloud.error().text);
  // Same object where it stood, give or take kMatchDistance: shift the world-frame grasps and
  // their base poses by the offset; the arm's joints stay valid under that pure translation.
  const Vec3 shift(object_.x() - hit_->position.x(), object_.y() - hit_->position.y(), 0);
  ngrasps_ = 0;
  for (grasp::Grasp gr : *g) {
    if (ngrasps_ >= kMaxMissionGrasps) break;
    gr.center += shift;
    gr.base.x += shift.x();
    gr.base.y += shift.y();
    grasps_[static_cast<std::size_t>(ngrasps_++)] = gr;
  }
  auto a = arena("modeling");
  if (!a) return a.error();
  auto pts = (*a)->alloc_array<pc::OrientedPoint>(std::max<std::size_t>(cloud->points.size(), 1));
  if (!pts) return pts.error();
  std::copy(cloud->points.begin(), cloud->points.end(), pts->begin());
  points_ = pts->subspan(0, cloud->points.size());
  points_resets_ = (*a)->resets();
  if (ngrasps_ == 0) return Error::make(Err::corrupt_data, "library %s holds no grasps", hit_->id);
  planned_mass_ = hit_->mass;  // what the stored grasps were planned for (0: not known)
  std::snprintf(detail_, sizeof detail_, "reused %s points=%zu grasps=%d", hit_->id, points_.size(), ngrasps_);
  return {};
}

// ---- arm postures for the chosen grasp -------------------------------------------------------
Status MissionWork::do_motions() {
  const hal::BoardDesc& d = board_.desc();
  const Pose2 base = board_.wheels().odometry().pose;
  const Pose3 arm_world = capture::arm_base_pose(d.arm, base);
  const Pose3 world_arm = arm_world.inverse(Eigen::Isometry);
  grasp::IkParams ik;
  ik.max_iterations = 80;
  // The planner keeps the arm's links off the desk at the grasp and pre-grasp postures, with
  // the desk as everything beyond its front edge; this checks every posture of the motion,
  // the approach included, against the desk's true rectangle: the wrist link origins over the
  // desk stay a link radius (5 mm to spare) above it.
  const double wrist_radius = d.arm.link_radius + 0.005;
  const double top = site_.desk.height + wrist_radius;
  auto wrist_clear = [&](const JointVector& q) {
    const kin::LinkFrames f = kin::link_frames(d.arm, q);
    for (int i = 4; i <= kArmJoints; ++i) {
      const Vec3 o = arm_world * f[static_cast<std::size_t>(i)].translation();
      if (o.z() < top && nav::distance_to_rect(site_.desk.rect, o.head<2>(), nullptr) < wrist_radius) return false;
    }
    return true;
  };
  // The arm moves joint-linearly between postures (hal::Arm): the open hand's way from where
  // the arm is to the pre-grasp, sampled every kSweepStepRad, must stay off the model (the
  // planner's voxels; the desk there is only its rectangle, not the half-space below its top)
  // and the desk. The approach itself is the planner's: it swept the hand in from 10 cm back.
  std::optional<grasp::VoxelModel> model;
  if (plan_ && !hit_) {
    model = plan_->model();
    model->table_z = -1e9;
  }
  auto hand_touches = [&](const JointVector& q) {
    const Pose3 flange = arm_world * kin::flange_pose(d.arm, q);
    grasp::HandPose hp;
    hp.closing = flange.linear().col(0);
    hp.approach = flange.linear().col(2);
    hp.centre = flange.translation() + (d.gripper.flange_to_tip - 0.5 * d.gripper.pad_length) * hp.approach;
    const auto boxes = grasp::hand_boxes(d.gripper, hp, d.gripper.max_opening, 0);
    for (const grasp::Box& b : boxes)
      for (int c = 0; c < 8; ++c) {
        const Vec3 corner = b.centre + b.axes * Vec3((c & 1 ? 1 : -1) * b.half.x(), (c & 2 ? 1 : -1) * b.half.y(),
                                                      (c & 4 ? 1 : -1) * b.half.z());
        if (corner.z() < site_.desk.height && nav::distance_to_rect(site_.desk.rect, corner.head<2>(), nullptr) < 0.005)
          return true;
      }
    return model && grasp::hand_collides(boxes, *model, plan_->hierarchy());
  };
  auto sweep_clear = [&](const JointVector& a, const JointVector& b) {
    const int n = std::max(1, static_cast<int>(std::ceil(max_joint_travel(a, b) / kSweepStepRad)));
    for (int k = 1; k <= n; ++k) {
      const JointVector q = joint_lerp(a, b, static_cast<double>(k) / n);
      if (hand_touches(q) || !wrist_clear(q)) return false;
    }
    return true;
  };
  const JointVector start = board_.arm().state().q;
  char why[96] = "no grasps";
  // Only grasps reaching in from the near side or from above are tried (see do_plan).
  const Vec2 seen = seen_direction();
  for (int r = 0; r < ngrasps_; ++r) {
    const grasp::Grasp& g = grasps_[static_cast<std::size_t>(r)];
    if (grasp::approaches_from_unseen_side(g.approach, seen)) {
      std::snprintf(why, sizeof why, "grasp %d: reaches in from the unseen side", r + 1);
      continue;
    }
    // The flange pose the planner solved, in the world, then in the arm frame of here.
    const Pose3 flange_world = capture::arm_base_pose(d.arm, g.base) * kin::flange_pose(d.arm, g.joints);
    const Pose3 grasp_arm = world_arm * flange_world;
    const Vec3 approach_arm = world_arm.linear() * g.approach.normalized();
    auto solve = [&](const Pose3& target, const JointVector& seed) {
      const JointVector seeds[] = {seed, g.joints, d.arm_home};
      return grasp::solve_ik(d.arm, target, seeds, ik);
    };
    // kPathSteps even steps from `from` to `to`'s position with `from`'s orientation, each
    // seeded by the one before; false if a step does not solve or the solver jumps to another
    // arm configuration (a joint turning further than kMaxPathJointStep between neighbours).
    auto solve_line = [&](const Pose3& from, const Pose3& to, const JointVector& seed, JointPath& path) {
      path.count = 0;
      JointVector prev = seed;
      for (int k = 1; k <= kPathSteps; ++k) {
        Pose3 wp = from;
        wp.translation() += (to.translation() - from.translation()) * (static_cast<double>(k) / kPathSteps);
        auto q = solve(wp, prev);
        if (!q) return false;
        if (max_joint_travel(prev, *q) > kMaxPathJointStep) return false;
        path.q[static_cast<std::size_t>(path.count++)] = prev = *q;
      }
      return true;
    };
    auto q_grasp = solve(grasp_arm, g.joints);
    if (!q_grasp) {
      std::snprintf(why, sizeof why, "grasp %d: not reachable from the base pose reached", r + 1);
      continue;
    }
    GraspMotion m;
    m.grasp = g;
    m.rank = r + 1;
    // The jaws open only as far as the planner checked the way in with (the contacts' clearance
    // and the board's approach margin): fully open, a finger stands further out along the
    // closing axis, and on a closing axis tilted down, lower than the planner saw it.
    m.opening = grasp::approach_opening(d.gripper, d.voxel_size, g.closing, g.width, d.approach_margin);
    Pose3 pre = grasp_arm;
    pre.pretranslate(-0.10 * approach_arm);
    auto q_pre = solve(pre, *q_grasp);
    if (!q_pre) {
      std::snprintf(why, sizeof why, "grasp %d: pre-grasp not reachable", r + 1);
      continue;
    }
    m.pre = *q_pre;
    bool ok = true;
    for (int k = 0; k < kApproachSteps && ok; ++k) {
      Pose3 wp = grasp_arm;
      wp.pretranslate(-0.10 * (1.0 - static_cast<double>(k + 1) / kApproachSteps) * approach_arm);
      auto q = solve(wp, k == 0 ? m.pre : m.approach[static_cast<std::size_t>(k - 1)]);
      if (!q) ok = false;
      else m.approach[static_cast<std::size_t>(k)] = *q;
    }
    Pose3 lift = grasp_arm;
    lift.pretranslate(Vec3(0, 0, 0.10));
    if (!ok || !solve_line(grasp_arm, lift, *q_grasp, m.lift)) {
      std::snprintf(why, sizeof why, "grasp %d: approach or lift not reachable", r + 1);
      continue;
    }
    bool clear = wrist_clear(m.pre);
    for (const JointVector& q : m.approach) clear = clear && wrist_clear(q);
    if (!clear) {
      std::snprintf(why, sizeof why, "grasp %d: the wrist would touch the desk", r + 1);
      continue;
    }
    const JointVector& lifted = m.lift.q[static_cast<std::size_t>(m.lift.count - 1)];
    Pose3 above = pre;
    above.pretranslate(Vec3(0, 0, 0.10));
    if (auto q = solve(above, m.pre)) {
      m.above = *q;
      m.has_above = sweep_clear(start, m.above) && sweep_clear(m.above, m.pre);
    }
    if (!m.has_above && !sweep_clear(start, m.pre)) {
      std::snprintf(why, sizeof why, "grasp %d: the hand would sweep through the object or the desk on its way", r + 1);
      continue;
    }
    // Carry: the object drawn in towards the base at lift height; handover: raised so the
    // object reaches the person's hand height and pushed forward. Where a line does not
    // solve the arm stays where it is (the base does the carrying).
    Pose3 carry = lift;
    carry.translation().x() = std::min(carry.translation().x(), 0.32);
    const bool carry_ik = solve_line(lift, carry, lifted, m.carry);
    if (!carry_ik) m.carry = JointPath{{lifted}, 1};
    const Pose3 carried = carry_ik ? carry : lift;
    const double object_z = g.center.z() + 0.10;  // the object centre after the lift, world
    Pose3 hand = carried;
    hand.pretranslate(Vec3(0, 0, std::clamp(site_.person_hand_height - 0.15 - object_z, 0.0, 0.35)));
    hand.translation().x() = std::max(hand.translation().x(), 0.45);
    const JointVector& at_carry = m.carry.q[static_cast<std::size_t>(m.carry.count - 1)];
    const bool hand_ik = solve_line(carried, hand, at_carry, m.handover);
    if (!hand_ik) m.handover = JointPath{{at_carry}, 1};
    motion_ = m;
    std::snprintf(detail_, sizeof detail_,
                  "grasp rank=%d F=%.3f width=%.1fmm opening=%.1fmm center=%.3f,%.3f,%.3f approach=%.2f,%.2f,%.2f "
                  "closing=%.2f,%.2f,%.2f carry=%s handover=%s",
                  m.rank, g.F, g.width * 1000, m.opening * 1000, g.center.x(), g.center.y(), g.center.z(), g.approach.x(), g.approach.y(),
                  g.approach.z(), g.closing.x(), g.closing.y(), g.closing.z(), carry_ik ? "ik" : "lift", hand_ik ? "ik" : "lift");
    return {};
  }
  return Error::make(Err::infeasible, "no planned grasp reachable here (%s)", why);
}

Status MissionWork::do_store() {
  // The grasps with the mass they were planned for: after a re-plan, the weighed one.
  auto e = library_.store(board_.storage(), object_, look_, points_, grasps(), board_.clock().now_us(), planned_mass_,
                          plan_mass_ > 0);
  if (!e) return Error::make(e.error().code, "library: %s", e.error().text);
  stored_ = *e;
  std::snprintf(detail_, sizeof detail_, "stored %s points=%d grasps=%d", (*e)->id, (*e)->points, (*e)->grasps);
  return {};
}

}  // namespace magpie::fw
