// Dense oriented points from one close view pair, as the paper's §3 does it, refined:
// the features tracked in both views (with their SfM points; optionally also those tracked in
// the first only, at their SfM point's projection in the second) are Delaunay-triangulated in
// the first view (cv::Subdiv2D); every triangle is filled pixel by pixel (every `stride`-th pixel)
// by the affine map the triangle's three corners define between the views; each predicted
// correspondence is moved onto the epipolar line and refined by a sub-pixel NCC search along
// it with an affine-warped window; the match is triangulated and gets the triangle's normal,
// oriented towards the cameras, and the first view's colour. Points are rejected when the
// window lacks texture, NCC is low (photo-consistency), the best match sits at the edge of the
// search, or the point leaves its triangle's plane.
#pragma once
#include <array>
#include <cstdint>
#include <memory_resource>
#include <unordered_map>
#include <vector>

#include "algo/core/budget.hpp"

#include "algo/core/result.hpp"
#include "algo/model/bundle_adjust.hpp"
#include "algo/model/frame_source.hpp"
#include "algo/pointcloud/oriented_point.hpp"

namespace magpie::model {

struct DenseParams {
  int stride = 2;              // pixel step of the fill (1 = every pixel)
  int half_window = 3;         // NCC window (2h+1)^2
  int search_px = 2;           // search along the epipolar line, +- px
  double min_ncc = 0.85;       // photo-consistency
  double min_texture = 3.0;    // grey-level std dev of the window
  // The camera's grey-level noise (std dev; 0: not modelled, the firmware's choice: see
  // fw::streaming_model_config). A true match of a window whose grey-level variance is v,
  // seen with independent noise of variance s^2 in both views, correlates only 1 - s^2 / v on
  // average: a faint window cannot reach min_ncc even where it matches. With noise, the NCC a
  // window must reach is min_ncc scaled by that expected correlation, never below
  // min_ncc_floor, and v (and the min_texture test) counts only what the window's linear ramp
  // leaves (NCC matches a ramp at every shift).
  double noise_grey = 0;
  double min_ncc_floor = 0.5;
  double max_edge_px = 45;     // longer Delaunay edges span gaps or depth jumps
  double max_edge_m = 0.03;    // so do triangles whose corners lie far apart in space: a rim
                               // corner and a desk corner behind it give a plane in mid-air
  // Where the surface is flat, longer triangles (up to these) are filled too: a smooth face
  // has few corners, so its triangles are long, and an affine transfer stays right across a
  // plane. Flat: the far corner of every neighbouring triangle (at least two; Delaunay
  // neighbours across each edge) lies within flat_tol_m of the triangle's plane. A curved
  // surface, an edge between faces or a rim over the desk has a neighbour off the plane.
  // 0: off.
  double flat_edge_px = 0;
  double flat_edge_m = 0.065;
  double flat_tol_m = 0.001;
  // Pixels too plain to match (below min_texture) in a triangle whose textured pixels matched:
  // when at least vouch_min of its pixels had texture and at least vouch_share of those passed
  // every test, the triangle is a photo-consistent piece of the surface, and its plain pixels
  // take the affine transfer as it is (on the epipolar line, triangulated, so on the triangle's
  // plane: what refinement would converge to on a blank patch). A triangle nothing in it could
  // vouch for (a blank face between silhouette corners) stays empty. 0: off.
  // vouch_every: of the plain pixels, every n-th along each axis of the fill grid (n = 2: a
  // quarter of them; plain stretches are smooth, coverage needs no finer grid).
  double vouch_share = 0;
  int vouch_min = 4;
  int vouch_every = 1;
  // Vouched pixels on a curved patch instead of the triangle's plane: a triangle is a chord of
  // a curved surface (on the banana, radius about 18 mm, a 2 cm triangle's middle lies about
  // 3 mm inside it). Each corner gets a normal, the angle-weighted mean of the normals of this
  // pair's triangles about it that face within curve_max_deg of this one (at least
  // curve_min_tris of them); the patch through the three corners is the quadratic one whose
  // rise over each edge matches its corners' normals (a circular arc's sagitta: at barycentric
  // l it rises 1/2 sum over edges ij of l_i l_j (n_j - n_i) . (X_j - X_i) along the triangle's
  // normal), and a vouched pixel is placed where its ray meets it. A corner without a normal,
  // or an edge rising more than curve_max_rise of its length at its middle (a corner's normal
  // off: a rim over the desk), leaves the triangle flat. Off in the firmware: on the banana at
  // 60 views its vouched points on curved patches came 4.78 -> 3.27 mm nearer at the 90th
  // percentile, but the model's p90 did not follow (3.62 -> 3.71 mm; README, Benchmarks).
  bool curve_vouched = false;
  double curve_max_deg = 70;
  int curve_min_tris = 3;
  double curve_max_rise = 0.2;
  // Vouched pixels of a curved patch take its normal there (the corners' normals interpolated),
  // not the triangle's.
  bool curve_normals = false;
  // The plane test of matched pixels measures the distance to the curved patch instead.
  bool curve_test = false;
  double max_grazing_deg = 78; // triangle normal vs viewing ray
  double plane_tol = 0.004;    // point-to-triangle-plane distance, in units of depth
};

// The NCC a window of grey-level variance `var` must reach (DenseParams::noise_grey).
double required_ncc(const DenseParams& p, double var);

struct DensePairInput {
  const Frame* a = nullptr;
  const Frame* b = nullptr;
  BaCamera ca, cb;
  std::vector<cv::Point2f> pa, pb;  // features tracked in both views
  std::vector<Vec3> X;              // their SfM points
  // Per feature, 1 when pb is not a tracked position but the projection of X in b (its track
  // ended before b: ModelConfig::dense_project_corners); empty: every feature tracked in both.
  // Such corners need no check of their own: a wrong one (hidden in b, or its SfM point off)
  // gives a transfer whose pixels fail NCC, the search or the plane, and what passes is judged
  // again against the other pairs' points (PointRefiner).
  std::vector<std::uint8_t> projected;
};

struct DenseStats {
  int triangles = 0, triangles_used = 0;
  int flat_used = 0;  // of those, long ones filled because their neighbourhood is flat
  long pixels = 0, accepted = 0;
  long rej_texture = 0, rej_ncc = 0, rej_edge = 0, rej_plane = 0;
  long vouched = 0;  // plain pixels accepted on their triangle's word (DenseParams::vouch_share)
  long vouched_curved = 0;  // of those, placed on a curved patch (DenseParams::curve_vouched)
  // Of those, triangles with a corner projected (DensePairInput::projected) and their points.
  int projected_used = 0;
  long projected_accepted = 0;
  bool full = false;  // `out` reached its capacity (fixed memory): the pair was cut short
};

// One pair in resumable form: the constructor triangulates the features (Subdiv2D), step()
// fills triangles until the budget's deadline (checked every few triangles).
// Appends to `out` up to its reserved capacity, never beyond (it must not grow in the arena).
class DensePair {
 public:
  DensePair(const DensePairInput& in, const Intrinsics& K, const DenseParams& p);
  StepState step(const Budget& budget, std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st);
  const Error& error() const { return error_; }

 private:
  void fill_triangle(std::size_t ti, std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st);
  // The quadratic patch over a triangle (DenseParams::curve_vouched): its corners, the
  // barycentric frame of its plane, each edge's curvature term and the corners' normals.
  struct Patch {
    bool curved = false;
    Vec3 X0 = Vec3::Zero(), e1 = Vec3::Zero(), e2 = Vec3::Zero(), n = Vec3::UnitZ();
    double d00 = 0, d01 = 0, d11 = 0, den = 1;
    double k[3] = {0, 0, 0};  // edges 01, 12, 20: (n_j - n_i) . (X_j - X_i)
    Vec3 vn[3];
  };
  void make_patch(const int id[3], const Vec3& n, Patch& c) const;
  // The patch's rise over its plane above the plane point nearest Y, and that point's
  // barycentric coordinates (clamped into the triangle).
  double patch_rise(const Patch& c, const Vec3& Y, double l[3]) const;
  // X on the triangle's plane moved along its ray from view a onto the patch; its normal there.
  Vec3 onto_patch(const Patch& c, const Vec3& X, Vec3& normal) const;
  bool flat_neighbourhood(const int id[3], const Vec3& n, const Vec3& X0) const;
  // The feature ids of a Delaunay triangle's corners; false for one on Subdiv2D's outer frame.
  bool corner_ids(const cv::Vec6f& t, int id[3]) const;
  // Pixel (x, y) of view a carried into b by the triangle's affine map A and moved onto its
  // epipolar line l (normalised); false when the line is degenerate.
  bool predict_on_epipolar(const cv::Matx23d& A, int x, int y, Vec3& l, Vec2& q) const;
  // Appends the point X seen at pixel (x, y) of view a with normal n; false when `out` is full.
  bool emit(int x, int y, const Vec3& X, const Vec3& n, std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st);
  struct Key {
    std::size_t operator()(const cv::Point2f& q) const;
  };

  const DensePairInput& in_;
  Intrinsics K_;
  DenseParams p_;
  Error error_;
  bool failed_ = false, counted_ = false;
  std::unordered_map<cv::Point2f, int, Key> index_;
  std::vector<cv::Vec6f> tris_;
  // Per Delaunay edge (its two corner ids packed, smaller first), the third corner of each
  // triangle on it; sorted by edge (flat_neighbourhood looks them up).
  std::vector<std::pair<std::uint64_t, int>> edge_opposite_;
  // Curved patches: per triangle of tris_, its corner ids and normal towards view a (zero: a
  // triangle the fill would not use), and (corner id, triangle) sorted by corner.
  std::vector<std::array<int, 3>> tri_ids_;
  std::vector<Vec3> tri_n_;
  std::vector<std::pair<int, int>> corner_tris_;
  std::size_t next_ = 0;
  Mat3 F_;
  Vec3 Ca_;
  std::vector<float> tpl_;
  std::vector<float> ofs_x_, ofs_y_;  // the triangle's warped window offsets in b
  std::vector<cv::Point> plain_;      // the triangle's pixels too plain to match (vouch_share)
};

// Runs a DensePair to the end in one call.
Status densify_pair(const DensePairInput& in, const Intrinsics& K, const DenseParams& p,
                    std::pmr::vector<pc::OrientedPoint>& out, DenseStats& st);

}  // namespace magpie::model
