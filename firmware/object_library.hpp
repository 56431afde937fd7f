// The object library: models and grasps of objects met before, kept in Storage so the robot
// skips modeling and planning when it meets the same object again.
//
// Files (flat names, each written with write_atomic):
//   library.json        index: {"version": 1, "next_id": N, "entries": [{id, stored_us, position,
//                       dims, points, grasps, hist}, ...]}
//   library.bak.json    the previous index, kept so a corrupt index never loses entries
//   lib-<id>.ply        oriented points (binary PLY: x y z nx ny nz red green blue), world frame
//   lib-<id>-grasps.json the ranked grasps (issue #5 layout: center, approach, closing, width,
//                       base_pose, joints ...), world frame
// A new entry's model and grasps are written first and the index last, so a write cut off at
// any point leaves the previous index, and every entry it names, intact.
//
// Signature (why this one): the model and its grasps are in the WORLD frame, anchored where
// the object stood, so a stored entry is directly usable only for an object standing where it
// stood (its base poses and joints then still hold after a pure translation). The match is
// therefore position (within kMatchDistance) AND appearance: a hue/saturation histogram of
// the object's neighbourhood in the first capture view, compared by histogram intersection.
// A different object at the same spot looks different; the same object moved far away is
// modeled afresh (registration of a stored model to a moved object is future work).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/result.hpp"
#include "algo/grasp/planner.hpp"
#include "algo/pointcloud/oriented_point.hpp"
#include "hal/storage.hpp"

namespace magpie::fw {

constexpr int kHistBins = 32;  // 8 hue x 4 saturation
struct Appearance {
  std::array<float, kHistBins> hist{};
  int pixels = 0;  // pixels that counted (bright enough to have a hue)
};

// Histogram of a square window (half size `half` px) around (cx, cy) of an RGB image.
Appearance appearance_of(const std::uint8_t* rgb, int width, int height, double cx, double cy, int half);
// Histogram intersection in [0, 1] (1: identical distributions).
double appearance_similarity(const Appearance& a, const Appearance& b);

struct LibraryEntry {
  char id[16] = {};
  std::uint64_t stored_us = 0;  // board time when stored
  Vec3 position = Vec3::Zero();  // where the object stood (the mission's given position)
  Vec3 dims = Vec3::Zero();      // model bounding box [m]
  int points = 0, grasps = 0;
  // The mass the grasps were planned for [kg] (0: not known), and whether it was weighed in the
  // hand (a re-plan for the weighed mass) or the model's volume times the density prior.
  double mass = 0;
  bool weighed = false;
  Appearance look;
};

constexpr int kMaxLibraryEntries = 16;
constexpr double kMatchDistance = 0.05;   // [m]
constexpr double kMatchSimilarity = 0.75;

class ObjectLibrary {
 public:
  // Reads the index (or its backup if the index is corrupt). No index at all: empty library.
  // Returns an error only when both are unreadable; `note()` says which one was used.
  Status load(const hal::Storage& st);
  int count() const { return count_; }
  const LibraryEntry& at(int i) const { return entries_[i]; }
  const LibraryEntry* find(std::string_view id) const;
  const char* note() const { return note_; }
  // Best entry at `position` that looks like `look`, or null.
  const LibraryEntry* match(const Vec3& position, const Appearance& look, double* similarity) const;

  // Writes model, grasps, then the index. On error the library (in memory and on storage)
  // stays as it was. `mass`: what the grasps were planned for (`weighed`: in the hand).
  Result<const LibraryEntry*> store(hal::Storage& st, const Vec3& position, const Appearance& look,
                                    std::span<const pc::OrientedPoint> points, std::span<const grasp::Grasp> grasps,
                                    std::uint64_t now_us, double mass = 0, bool weighed = false);
  Status forget(hal::Storage& st, std::string_view id);

  Result<pc::PointCloud> load_model(const hal::Storage& st, const LibraryEntry& e) const;
  Result<std::vector<grasp::Grasp>> load_grasps(const hal::Storage& st, const LibraryEntry& e) const;

 private:
  Status write_index(hal::Storage& st, const LibraryEntry* entries, int n, int next_id);
  LibraryEntry entries_[kMaxLibraryEntries];
  int count_ = 0;
  int next_id_ = 1;
  char note_[120] = "empty";
};

// A name a console export may write to storage: FILE.ply, and none of the files the library
// keeps (its index and backup, an entry's model or grasps), which an export would overwrite.
Status check_export_name(const char* name);

// Serialisations (exposed for tests and tools).
std::string points_to_ply(std::span<const pc::OrientedPoint> points);
std::string grasps_to_json_text(std::span<const grasp::Grasp> grasps);
Result<std::vector<grasp::Grasp>> parse_grasps_json(std::string_view text);

}  // namespace magpie::fw
