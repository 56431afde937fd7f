// Patch expansion after the dense pairs (in the spirit of PMVS's expansion step): the dense
// stage fills Delaunay triangles of tracked features, so a part of the surface where the KLT
// tracks die within a frame or two (an apple's dark lower half, seen at 45-78 degrees) gets
// no triangle and no point, though the kept views see it. With the poses known, the model
// grows there from its own points instead: from each point (its refit normal), candidates a
// step away on its tangent plane in a few directions, where the occupancy grid holds no point
// yet, are judged in the kept views that face them (normal within max_view_deg of the ray,
// inside the image):
//  - textured (the reference view's window, the most frontal one, varies by min_texture grey
//    levels or more): the window is carried by the candidate's plane into the other views
//    and correlated there (NCC); the depth along the reference ray is searched in a few steps
//    and the candidate is taken where at least min_views other views reach min_ncc;
//  - plain: a Lambertian surface looks the same from every side, so the window must be plain
//    in at least min_views other views too, with its mean grey level within plain_mean_tol of
//    the reference's; the candidate stays on its seed's plane, and a chain of plain candidates
//    ends after plain_generations steps from the last textured (or original) point.
// With verify_seeds an original point seeds only once the same judgement, made where it
// stands, agrees (and with drop_unverified one its views contradict leaves the model); with
// detrend the windows are judged about their shading plane (a smooth ramp matches itself at
// any depth along it).
// A candidate below the floor (the desk plane, or the model's lowest point without one) or
// outside the crop is not tried. Accepted points take their seed's normal and the reference
// view's colour, are appended to the model and seed candidates of their own (one queue).
//
// Resumable: step() marks the occupancy of the points in chunks, then expands seeds in chunks
// until the budget's deadline, then removes the dropped points in chunks. Memory: the
// occupancy bits over the points' bounding box (plus a margin), a bit per original point and
// two bytes per new point from the given resource; new points only up to the model vector's
// reserved capacity and max_new.
#pragma once
#include <cstdint>
#include <memory_resource>
#include <span>
#include <vector>

#include "algo/core/budget.hpp"
#include "algo/core/geometry.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/frame_source.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct ExpandParams {
  bool enabled = false;
  double step_m = 0.003;        // candidate distance from its seed, on the seed's tangent plane
  int directions = 6;           // candidates per seed, evenly spread round the normal
  double cell_m = 0.0025;       // occupancy cells: a candidate whose cell holds a point is not tried
  int half_window = 3;          // (2h+1)^2 window
  double min_texture = 3.0;     // grey-level std dev of the reference window
  double min_ncc = 0.8;
  int min_views = 2;            // other views that must agree
  int max_views = 4;            // other views tried (the most frontal after the reference)
  double max_view_deg = 80;     // normal vs viewing ray
  double depth_step_m = 0.0005; // textured: depth search along the reference ray, +- depth_steps
  int depth_steps = 4;
  // Textured: the point found may lie at most this far off its seed's tangent plane (0: off).
  // Not taken (134 views, bench_model_rendered): 0.6 mm keeps the banana's p90 under 3 mm at
  // seed 2 (3.32 -> 2.95; seed 1 2.91 -> 2.73) but covers the drill 81.4 -> 80.3 % (seed 2
  // 80.0 -> 77.0) and the apple 84.7 -> 84.0 (seed 2 77.7 -> 76.1); 0.8 mm: banana 3.03 at seed 2.
  double max_plane_gap_m = 0;
  // Judge each window about its least-squares plane of grey levels (its shading ramp): the
  // texture is the spread left about that plane, the NCC is taken of what is left, and a plain
  // window must show the same plane (mean and slopes within plain_mean_tol over the half
  // window) in the other views. A smooth ramp correlates with any shift of itself along the
  // ramp, so its plain NCC says nothing of the depth: the banana's smooth shading grew sheets
  // 5-10 mm off its surface that passed NCC 0.8 in two views.
  bool detrend = false;
  double plain_mean_tol = 2.0;  // plain: grey-level mean difference allowed between views
  double plain_max_std = 4.0;   // plain: the other views' windows must vary less than this
  int plain_generations = 2;    // plain steps allowed after a textured or original point
  int max_reach = 8;            // steps allowed from an original point (0: no limit)
  int seed_min_cells = 5;       // an original point seeds only if this many of the 27 cells
                                // about it hold points (a stray point on the desk does not)
  bool reject_depth_edge = true;// textured: the best depth at the end of the search is no match
  // Desk-like: a point facing up (normal within acos(desk_like_cos) of `up`) lower than this
  // above the floor is a piece of the desk that segmentation left (matched a few mm off the
  // wood): it seeds nothing, and no candidate like it is taken.
  double desk_like_m = 0.015;
  double desk_like_cos = 0.8;
  // Refit and judge the whole model again (PointRefiner) when points were added: a new point
  // has its seed's normal, and one that no neighbour's plane agrees with goes.
  bool refine_after = false;
  // Seed verification: an original point seeds only when the views facing it agree where it
  // stands, as a candidate would be judged there: textured, the best depth of the search
  // within verify_max_shift steps of it; plain, seed_plain_share of the other views sampled
  // plain with its mean (and slopes). Most expanded points off the surface grew from dense
  // points already off it (the banana at seed 2: 357 of the 552 over 3 mm).
  bool verify_seeds = false;
  int verify_max_shift = 2;
  double seed_plain_share = 1.0;
  // An original point the refit did not fit within its radius (a sparse neighbourhood: the
  // lower sides, where growth is most needed) seeds too, from where it stands, when verified.
  bool weak_seeds = false;
  // A seed whose views disagree (textured: no depth of the search agrees; plain: not every view
  // sampled agrees) is off the surface: it leaves the model.
  bool drop_unverified = false;

  std::size_t max_new = 40000;  // points added at most
  double floor_margin_m = 0.002;// candidates stay this far above the desk plane
  int chunk = 64;               // seeds between deadline checks
};

struct ExpandStats {
  long seeds = 0, candidates = 0, tried = 0;
  long textured = 0, plain = 0;            // accepted
  long rej_desk = 0, rej_views = 0, rej_ncc = 0, rej_plain = 0, rej_floor = 0, rej_edge = 0, rej_gap = 0, rej_reach = 0, weak_seeds = 0, unverified_seeds = 0, dropped = 0;
  bool skipped = false;                    // grid too large or no room for new points
  double us = 0;                           // by the budget's clock (0 without one)
};

// A kept view: its pixels and its camera (x_cam = R X + t).
struct ExpandView {
  Frame frame;
  BaCamera cam;
};

struct ExpandFloor {
  bool plane = false;   // the desk plane up . x + offset = 0 (up: towards the object)
  Vec3 up = Vec3::UnitZ();
  double offset = 0;
  Vec3 centre = Vec3::Zero();  // the crop: horizontal distance (about `up`) from centre
  double radius = 0;           // 0: no crop
};

class PatchExpander {
 public:
  // seed_offsets: per point of `pts`, PointRefiner::set_plane_offsets (empty: every point seeds
  // from where it is); an original point seeds only when fitted, from its neighbours' plane.
  PatchExpander(std::pmr::vector<pc::OrientedPoint>& pts, std::span<const ExpandView> views, const Intrinsics& K,
                const ExpandParams& p, const ExpandFloor& floor, std::span<const float> seed_offsets,
                std::pmr::memory_resource* mr);
  StepState step(const Budget& budget);
  const ExpandStats& stats() const { return st_; }

 private:
  enum class Phase { bounds, mark, grow, compact, done };
  void unit();
  void grow_from(std::size_t i);
  bool try_candidate(const Vec3& X, const Vec3& n, int gen, Vec3& out, int& out_gen, int& ref);
  // What the views facing X say of a surface patch there with normal n (no counters touched).
  enum class Verdict { no_views, plain_fail, ncc_fail, depth_edge, plain, textured };
  struct Judgement {
    Verdict verdict = Verdict::no_views;
    Vec3 at = Vec3::Zero();  // textured: the best depth's point; plain: X
    int ref = -1;            // the reference view
    int shift = 0;           // textured: the best depth's step along the reference ray
  };
  Judgement judge(const Vec3& X, const Vec3& n, bool plain_allowed, bool seed);
  Vec3 seed_ = Vec3::Zero();  // the seed of the candidate being tried (on its plane)
  bool cell_of(const Vec3& x, std::size_t& c) const;
  bool occupied(const Vec3& x) const;
  double height(const Vec3& x) const;  // above the floor
  bool desk_like(const Vec3& x, const Vec3& n) const {
    return height(x) < p_.desk_like_m && n.dot(floor_.up) > p_.desk_like_cos;
  }
  void occupy(const Vec3& x);
  // Samples view v's grey image at the projections of the window's points Y; false when one
  // falls outside the image or behind the camera.
  bool sample(int v, const Vec3* Y, float* out) const;

  std::pmr::vector<pc::OrientedPoint>& pts_;
  std::span<const ExpandView> views_;
  std::span<const float> offsets_;
  Intrinsics K_;
  ExpandParams p_;
  ExpandFloor floor_;
  ExpandStats st_;
  std::pmr::memory_resource* mr_;
  Phase phase_ = Phase::bounds;
  std::size_t next_ = 0, original_ = 0, write_ = 0;
  Vec3 lo_ = Vec3::Zero();
  int dims_[3] = {0, 0, 0};
  double floor_min_ = 0;  // without a plane: the lowest point's height along `up`
  std::pmr::vector<std::uint64_t> bits_;
  std::pmr::vector<std::uint64_t> drop_;  // original points judged off the surface
  std::pmr::vector<std::uint8_t> gen_;    // per new point: plain steps since a textured one
  std::pmr::vector<std::uint8_t> reach_;  // per new point: steps from an original point
  std::vector<Vec3> centres_;
  std::vector<float> ref_, other_;
  std::vector<Vec3> Y_;
  std::vector<std::pair<double, int>> order_;
};

}  // namespace magpie::model
