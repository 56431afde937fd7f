// The modeling pipeline as the firmware's background job (issue 4 §7). The mission feeds it
// wrist-camera frames with the arm's pose of each as a prior while the arm moves; frames are
// tracked and matched to their predecessors as they arrive, so after finish_capture() only
// the pose refinement and the dense pairs remain. Everything lives in the board's "modeling"
// arena: the frame slots (grey at full size, colour at a quarter, carved at start()) and
// every container of the model::ModelJob. step() gives the slot back within a few ms of its
// deadline (each long unit — a bundle adjustment, a dense pair — is cut into chunks).
//
// Use from the mission:
//   start(cfg) -> add_frame(rgb, w, h, R, t) per view (x_cam = R x_world + t) ->
//   finish_capture() -> done() / failed() (error()) -> points()
// Either hand the job to the scheduler (Firmware::start_job(&fw.modeling())) or, when another
// background job holds the slot, call run(budget) from inside that job's slice.
#pragma once
#include <cstdint>
#include <optional>
#include <span>

#include "algo/model/model_job.hpp"
#include "firmware/command.hpp"
#include "firmware/memory.hpp"
#include "firmware/scheduler.hpp"

namespace magpie::fw {

struct ModelingConfig {
  model::Intrinsics K;
  int width = 640, height = 480;
  int max_frames = 134;
  model::PoseMode poses = model::PoseMode::prior;
  bool dense = true;
  std::size_t max_points = 200000;
  // Where the object stands (world frame): when set, the model keeps only what stands on the
  // desk plane within segment_radius of it (algo/model/desk_segment.hpp).
  bool segment = false;
  Vec3 object = Vec3::Zero();
  double segment_radius = 0.15;
  int max_features = 1500;  // per frame; bounds the features kept in the arena
  // Frames whose pixels are kept for the dense stage (FrameStore); a longer stream keeps every
  // k-th. 60 keeps all of a 60-view capture (21 MiB) and every 3rd of 134 (45 + 4 pass-through
  // slots, 17 MiB): 72 kept every 2nd of 134 (71 slots, 25 MiB), and refine / dense then
  // exhausted the 64 MiB arena on the cracker box, banana and apple. With frames as the store
  // keeps them now (grey + colour at a quarter), 67 (every 2nd of 134) fits (high-water 35-46
  // MiB) and covers more, but is not taken: 134 views, side by side with 60, one run each
  // (bench_model_rendered, BENCH_KEEP_FRAMES=67): apple 76.7 -> 79.2 %, drill 73.3 -> 80.1,
  // banana 88.0 -> 93.5, built-in can 89.2 -> 95.9, built-in box 89.8 -> 92.3, mustard 85.8 ->
  // 88.0, cracker box 92.7 -> 90.9, the rest within 1 point; but median distance cracker box 0.60 -> 1.15 mm and built-in box 0.62 -> 1.06 (over
  // 1 mm), soup can 0.66 -> 0.96, banana normals 12.9 -> 16.7 deg, and job CPU over 5 s on six
  // objects (mustard 6.8 s: more keyframes to describe, match and refill). With max_features
  // 1000 as well: apple 81.6, drill 80.3, but cracker box 1.17 mm, banana normals 15.2,
  // mustard 5.5 s. The
  // medians are not the dense pairs' shorter baselines (partners at 14 or 20 degrees at least:
  // cracker box 1.19 / 1.20 mm), the vouched or projected corners, the 200k cap, the matching
  // or the prior weights; with exact priors the cracker box is 0.16 mm either way. It is the
  // keyframes: every 2nd frame a keyframe with every 3rd kept (ModelConfig::keyframe_every)
  // gives the cracker box 1.17 mm; the same 45 keyframes with every 2nd frame kept, 0.61 (87.0 %
  // covered, was 92.7).
  // Not the bundle adjustment's stop (1e-5: 1.15 mm), its Huber knee (1.0 px: 1.16) or a
  // stricter forward-backward check (0.25 px: 1.22). Not seed 1's luck alone: every 2nd kept at
  // seeds 2 and 3, 0.43 -> 0.57 and 0.56 -> 0.86 mm. Two dense partners a view instead (ModelConfig::
  // dense_partners; 84-89 pairs, dense stage about twice the CPU): apple 79.2 %, drill 75.5.
  int keep_frames = 60;
};

// The pipeline's configuration for a firmware capture: a stream of frames (KLT between
// consecutive ones) with arm-pose priors, growing while the job runs. Benchmarks build the
// same job from it, so what they measure is what the robot runs.
model::ModelConfig streaming_model_config(const ModelingConfig& cfg);

// Captured frames in the arena: grey at full size (tracking, dense matching) and colour at a
// quarter of each side (point colours only), 364 KiB per VGA frame. A stream longer than
// `keep` frames keeps every k-th frame for the dense stage (k = ceil(capacity / keep)); the
// others pass through a small ring of slots that is reused once the job has tracked them
// (tracking needs each frame once; 134 VGA frames would not fit the arena beside the model).
class FrameStore final : public model::FrameSource {
 public:
  static constexpr int kColourDiv = 4;
  static constexpr int kPassSlots = 4;  // frames in flight between capture and tracking
  Status reset(Arena& arena, int width, int height, int capacity, int keep = 0 /* 0: every frame */);
  void clear() { *this = FrameStore{}; }  // no frames, no capacity (the arena is not touched)
  // `tracked`: frames the job has finished tracking (a pass-through slot holding a frame not yet
  // tracked is never overwritten: Err::busy).
  Status add(const std::uint8_t* rgb, int width, int height, int tracked);
  // add() would take the next frame now (its slot holds no frame that is not yet tracked).
  bool can_add(int tracked) const;
  int count() const override { return count_; }
  int capacity() const { return capacity_; }
  int kept_every() const { return every_; }
  bool keeps(int index) const override { return index >= 0 && index < count_ && index % every_ == 0; }
  Result<model::Frame> load(int index) const override;

 private:
  int slot_of(int index) const;
  std::span<std::uint8_t> gray_, colour_;
  std::span<std::int32_t> owner_;  // per slot: the frame it holds, -1 none
  int w_ = 0, h_ = 0, count_ = 0, capacity_ = 0, every_ = 1, kept_slots_ = 0;
};

class ModelingJob final : public BackgroundJob {
 public:
  explicit ModelingJob(MemoryMap& memory) : memory_(memory) {}

  // Resets the modeling arena and begins a capture; an earlier model is forgotten.
  Status start(const ModelingConfig& cfg);
  // Copies one frame (interleaved RGB) and its pose prior; only while the capture is open.
  Status add_frame(const std::uint8_t* rgb, int width, int height, const Mat3& R, const Vec3& t);
  Status finish_capture();

  bool started() const { return job_.has_value(); }
  bool capturing() const { return job_ && job_->capture_open(); }
  // add_frame() has a slot for the next frame: false while tracking lags the pass-through slots.
  bool ready_for_frame() const { return capturing() && frames_.can_add(job_->summary().frames); }
  bool done() const { return state_ == StepState::done; }
  bool failed() const { return state_ == StepState::failed; }
  const Error& error() const { return error_; }
  std::span<const pc::OrientedPoint> points() const;
  const model::ModelJob* model() const { return job_ ? &*job_ : nullptr; }
  int frames() const { return frames_.count(); }
  std::size_t arena_high_water() const { return arena_ ? arena_->high_water() : 0; }
  std::size_t arena_capacity() const { return arena_ ? arena_->capacity() : 0; }

  // One slice with the caller's budget (e.g. inside the mission's own background job).
  StepState run(const Budget& budget);
  // BackgroundJob: a slice measured by the board's stopwatch; true when done or failed.
  const char* name() const override { return "model"; }
  bool step(std::uint32_t budget_us, const hal::Clock& clock) override;

 private:
  MemoryMap& memory_;
  Arena* arena_ = nullptr;
  FrameStore frames_;
  std::optional<model::ModelJob> job_;
  StepState state_ = StepState::running;
  Error error_;
};

// `model status` and `model export FILE.ply`; the group's context is the Firmware.
std::span<const Command> model_commands();


}  // namespace magpie::fw
