// The mission's background job: the parts of the mission that take long or allocate. The
// mission task asks for one piece of work at a time (request()), the scheduler steps it with
// what is left of each tick, and the task reads the result once done() says so.
//   prepare       site map from Storage, the library index, the standoff poses (the near one
//                 and, where the map leaves room, one on the far side of the object)
//   capture_plan  viewpoints around the object from where the base really stands (per leg);
//                 the first leg's also starts the firmware's streaming ModelingJob
//   capture_frame one camera frame at the current viewpoint into that job, with the arm's
//                 measured pose as its prior (the first one also gives the appearance
//                 signature and the library look-up)
//   track         the job tracks the frames so far while the arm moves to the next viewpoint
//   model         the capture closed: the job's pose refinement and dense pairs -> oriented
//                 points (cropped to the object: above the desk, near the given position)
//   plan          grasp::PlanJob on those points with the site's desk edge
//   load_library  the matched entry's model and grasps (shifted to where the object is now)
//   motions       IK of pre-grasp, approach, lift, carry and handover for the best grasp that
//                 solves from where the base really stands
//   store         model + grasps into the library
// Memory: frames, the model job and the cropped points live in the "modeling" arena, the
// planner in "planning"; each is reset when its work starts. OpenCV's temporaries and the
// JSON/PLY text are outside the arenas (job context, never a control task).
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "algo/capture/capture_plan.hpp"
#include "algo/core/arena.hpp"
#include "algo/grasp/plan_job.hpp"
#include "algo/model/arena_resource.hpp"
#include "algo/model/model_job.hpp"
#include "algo/model/standing_parts.hpp"
#include "algo/nav/route.hpp"
#include "firmware/model_job.hpp"
#include "firmware/object_library.hpp"
#include "firmware/scheduler.hpp"
#include "firmware/site.hpp"
#include "hal/board.hpp"

namespace magpie::fw {

class MemoryMap;

constexpr int kMaxMissionGrasps = 16;
// Capture legs: from the near standoff the arm sees the object's near half and its sides; the
// faces a grasp closes on across the object's depth need the far side, seen from a second
// standoff beyond the desk. Its leg is shorter: the sides are already seen.
constexpr int kMaxCaptureLegs = 2;
constexpr int kFarLegViews = 54;
constexpr int kMaxMissionFrames = capture::kMaxViewpoints + kFarLegViews;
constexpr int kApproachSteps = 4;
constexpr int kPathSteps = 6;
constexpr double kMaxPathJointStep = 0.6;  // [rad] between neighbouring path postures

// The capture plan's parameters for a leg (0 near, 1 far) on this board.
capture::CaptureParams mission_capture_params(const hal::BoardDesc& d, int leg);

// Postures along a straight line of the hand with its orientation held: the arm moves
// joint-linearly between neighbours, so a short spacing keeps the held object from swinging
// (a turned hand changes how gravity loads the pads) and the fingers on the line.
struct JointPath {
  std::array<JointVector, kPathSteps> q{};
  int count = 0;
};

// The arm postures of one grasp, solved for where the base really stands.
struct GraspMotion {
  grasp::Grasp grasp;
  int rank = 0;
  bool has_above = false;
  JointVector above{};    // pre-grasp raised, to come down onto it
  JointVector pre{};      // 10 cm back along the approach
  double opening = 0;     // [m] the jaws' opening from the pre-grasp in (grasp::approach_opening)
  std::array<JointVector, kApproachSteps> approach{};  // straight in; the last is the grasp
  JointPath lift;         // grasp -> 10 cm up
  JointPath carry;        // lifted -> drawn in over the base
  JointPath handover;     // carried -> raised and reaching forward towards the person
};

class MissionWork : public BackgroundJob {
 public:
  enum class Kind { none, prepare, capture_plan, capture_frame, track, model, plan, load_library, motions, store };

  // `modeling`: the firmware's modeling job (its `model status` shows the mission's capture).
  MissionWork(hal::Board& board, MemoryMap& memory, ModelingJob& modeling)
      : board_(board), memory_(memory), modeling_(modeling) {}
  const char* name() const override { return "mission"; }
  bool step(std::uint32_t budget_us, const hal::Clock& clock) override;

  // Sets up one piece of work (the caller then hands this job to the scheduler).
  void request(Kind k);
  Kind kind() const { return kind_; }
  bool done() const { return done_; }
  const Status& result() const { return result_; }
  double progress() const;

  // Inputs
  void set_object(const Vec3& p) { object_ = p; }
  // The mass the next plan is made for [kg] (the held object weighed); 0: the model's volume
  // times the density prior. A plan for a given mass that finds no grasp keeps the grasps of
  // the plan before it (the one in the hand still holds).
  void set_plan_mass(double kg) { plan_mass_ = kg; }
  // The density prior of a plan made for no given mass [kg/m^3] (`mission prior`; it stays set).
  void set_density_prior(double kg_m3) { density_ = kg_m3; }
  double density_prior() const { return density_; }
  void begin_mission();  // forgets everything of the previous mission

  // Results
  const Site& site() const { return site_; }
  int legs() const { return legs_; }
  const Pose2& standoff(int leg) const {
    return standoffs_[static_cast<std::size_t>(leg > 0 && leg < legs_ && leg < kMaxCaptureLegs ? leg : 0)];
  }
  void set_leg(int leg) {
    leg_ = leg > 0 && leg < legs_ ? leg : 0;
    went_far_ = went_far_ || leg_ > 0;
  }
  int leg() const { return leg_; }
  // The current (far) leg cannot be captured: the model is made from the legs before it.
  void drop_current_leg() {
    legs_ = std::max(1, leg_);
    leg_ = legs_ - 1;
  }
  // Near standoff -> far standoff round the desk (the potential field alone would drive into it).
  const nav::Route& far_route() const { return far_route_; }
  // The base set off for the far side (and may stand anywhere along far_route): it goes back
  // along that route before anything else.
  bool at_far_side() const { return went_far_; }
  void back_on_near_side() { went_far_ = false; }
  // The mass the last plan was made for (the model's, or the one given) [kg]; grasps from the
  // library: the mass stored with them (0 when the entry has none).
  double planned_mass() const { return planned_mass_; }
  // The way the camera looked at the object while capturing the near leg: grasps reach in
  // from this side or from above.
  Vec2 seen_direction() const { return (object_.head<2>() - Vec2(standoffs_[0].x, standoffs_[0].y)).normalized(); }
  const capture::CapturePlan& views() const { return views_; }
  int frames() const { return frames_; }
  int camera_failures() const { return camera_failures_; }
  bool reused() const { return hit_ != nullptr; }
  const LibraryEntry* library_hit() const { return hit_; }
  double hit_similarity() const { return hit_similarity_; }
  std::span<const grasp::Grasp> grasps() const { return {grasps_.data(), static_cast<std::size_t>(ngrasps_)}; }
  std::size_t points() const { return points_.size(); }
  // The object's model points of the last mission (modeled or from the library), for export;
  // empty when there are none or their arena has been reused since (a console `model` job).
  std::span<const pc::OrientedPoint> model_points();
  const char* detail() const { return detail_; }  // one line about the last finished work
  const LibraryEntry* stored() const { return stored_; }
  const GraspMotion& motion() const { return motion_; }
  ObjectLibrary& library() { return library_; }
  const ObjectLibrary& library() const { return library_; }

 private:
  Status do_prepare();
  std::optional<Pose2> find_standoff(double toward, double spread_deg) const;
  Result<nav::Route> route_between(const Pose2& from, const Pose2& to);
  Status do_capture_plan();
  StepState do_capture_frame(const Budget& b);
  StepState do_track(const Budget& b);
  StepState modeling_failed();
  Status take_frame();
  StepState do_model(const Budget& b);
  StepState keep_standing_parts(const Budget& b);
  StepState standing_parts_exhausted();  // the modeling arena ran out in the standing-parts pass
  StepState do_plan(const Budget& b);
  Status do_load_library();
  Status do_motions();
  Status do_store();
  Status crop_points(std::span<const pc::OrientedPoint> all);
  Result<Arena*> arena(const char* name);

  hal::Board& board_;
  MemoryMap& memory_;
  Kind kind_ = Kind::none;
  bool done_ = true;
  Status result_;
  char detail_[256] = {};

  Vec3 object_ = Vec3::Zero();
  Site site_;
  std::array<Pose2, kMaxCaptureLegs> standoffs_{};
  int legs_ = 1;
  int leg_ = 0;
  bool went_far_ = false;
  nav::Route far_route_;
  capture::CapturePlan views_;  // the current leg's viewpoints
  // Every leg's frames go into this job in capture order (its FrameStore keeps every k-th for
  // the dense stage, grey at full size and colour at a quarter, in the modeling arena).
  ModelingJob& modeling_;
  int frames_ = 0;        // frames captured this mission
  int frame_budget_ = 0;  // frames the modeling job was started for (every leg's views)
  Appearance look_;
  ObjectLibrary library_;
  const LibraryEntry* hit_ = nullptr;
  double hit_similarity_ = 0;
  const LibraryEntry* stored_ = nullptr;
  // Frames the camera failed to deliver (dropped, not yet exposed) this mission, each tried
  // again on the next ticks; the viewpoint's first failure starts its retry window.
  int camera_failures_ = 0;
  std::uint64_t retry_since_us_ = 0;
  bool retrying_ = false;

  // After the crop: only the parts of the model that stand on the site's desk (the model's
  // own desk plane is often not found: its dense pairs see little of the desk).
  std::optional<model::ArenaResource> parts_memory_;
  std::optional<model::StandingParts> parts_;
  std::optional<grasp::PlanJob> plan_;
  bool plan_started_ = false;
  double manip_ref_ = 0;
  std::span<pc::OrientedPoint> points_;
  std::uint32_t points_resets_ = 0;  // the modeling arena's reset count when points_ was filled
  std::array<grasp::Grasp, kMaxMissionGrasps> grasps_{};
  int ngrasps_ = 0;
  double plan_mass_ = 0;
  double density_ = grasp::VoxelParams{}.density;
  double planned_mass_ = 0;
  std::array<grasp::Grasp, kMaxMissionGrasps> kept_{};  // a plan's grasps while the next one runs
  int nkept_ = 0;
  GraspMotion motion_;
};

}  // namespace magpie::fw
