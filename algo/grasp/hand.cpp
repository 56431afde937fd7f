#include "algo/grasp/hand.hpp"

#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace magpie::grasp {

Mat3 HandPose::rotation() const {
  Mat3 r;
  r.col(0) = closing;
  r.col(1) = approach.cross(closing);
  r.col(2) = approach;
  return r;
}

std::array<Box, 3> hand_boxes(const GripperModel& g, const HandPose& pose, double opening, double sweep) {
  return hand_boxes_for_model(g, pose, opening, opening, sweep, 0);
}

std::array<Box, 3> hand_boxes_for_model(const GripperModel& g, const HandPose& pose, double inner, double opening,
                                        double sweep, double margin) {
  const Mat3 r = pose.rotation();
  auto make = [&](double x0, double x1, double y0, double y1, double z0, double z1) {
    Box b;
    const Vec3 lc(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1));
    b.centre = pose.centre + r * lc;
    b.axes = r;
    b.half = Vec3(0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * (z1 - z0));
    return b;
  };
  const double tip = g.pad_length / 2, back = tip - g.finger_length, half_open = opening / 2;
  if (!(margin > 0))
    return {make(half_open, half_open + g.finger_thickness, -g.pad_width / 2, g.pad_width / 2, back - sweep, tip),
            make(-half_open - g.finger_thickness, -half_open, -g.pad_width / 2, g.pad_width / 2, back - sweep, tip),
            make(-g.palm[0] / 2, g.palm[0] / 2, -g.palm[1] / 2, g.palm[1] / 2, back - g.palm[2] - sweep, back)};
  const double in = std::min(inner, opening) / 2, out = half_open + g.finger_thickness + margin;
  const double fy = g.pad_width / 2 + margin, tip_m = tip + margin;
  const double px = g.palm[0] / 2 + margin, py = g.palm[1] / 2 + margin;
  return {make(in, out, -fy, fy, back - sweep, tip_m), make(-out, -in, -fy, fy, back - sweep, tip_m),
          make(-px, px, -py, py, back - g.palm[2] - sweep, back)};
}

namespace {

struct CcdBox {
  const Box* box = nullptr;
  Vec3 cube_centre;  // for the voxel side
  double cube_half = 0;
};

void support_box(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Box& b = *static_cast<const CcdBox*>(obj)->box;
  const Vec3 d(ccdVec3X(dir), ccdVec3Y(dir), ccdVec3Z(dir));
  Vec3 p = b.centre;
  for (int i = 0; i < 3; ++i) p += (b.axes.col(i).dot(d) >= 0 ? 1.0 : -1.0) * b.half[i] * b.axes.col(i);
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

void support_cube(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const CcdBox& c = *static_cast<const CcdBox*>(obj);
  ccdVec3Set(out, c.cube_centre.x() + (ccdVec3X(dir) >= 0 ? c.cube_half : -c.cube_half),
             c.cube_centre.y() + (ccdVec3Y(dir) >= 0 ? c.cube_half : -c.cube_half),
             c.cube_centre.z() + (ccdVec3Z(dir) >= 0 ? c.cube_half : -c.cube_half));
}

bool box_hits_desk(const Box& b, double table_z) {
  double reach = 0;
  for (int i = 0; i < 3; ++i) reach += std::abs(b.axes(2, i)) * b.half[i];
  return b.centre.z() - reach < table_z;
}

// Whether one of the first `max_samples` points of box b's centre line along its approach axis,
// every half voxel from the front face back, lies in a solid cell (a surface voxel or inside):
// then the box certainly meets a voxel cube or the filled inside.
bool axis_hits_solid(const Box& b, const VoxelModel& m, int max_samples) {
  const Vec3 axis = b.axes.col(2);
  const int n = static_cast<int>(std::floor(2 * b.half.z() / (0.5 * m.h)));
  for (int i = n; i >= 0 && n - i < max_samples; --i)
    if (m.solid(b.centre + (-b.half.z() + i * 0.5 * m.h) * axis)) return true;
  return false;
}

// Whether box b meets a voxel cube of the model. The C cells' bounding spheres cull whole
// groups of voxels, then the B cells'; a centre test decides the clear voxel cases and the rest
// go to libccd's GJK.
bool box_hits_voxels(const Box& b, const VoxelModel& m, const Hierarchy& h) {
  const double hc = 0.5 * m.h;
  const double inflate = hc * std::sqrt(3.0);
  // Broad phase: the box's world AABB against the model's bounds.
  Vec3 ext = Vec3::Zero();
  for (int i = 0; i < 3; ++i) ext += (b.axes.col(i) * b.half[i]).cwiseAbs();
  if (((b.centre - ext).array() > (m.hi.array() + hc)).any() || ((b.centre + ext).array() < (m.lo.array() - hc)).any())
    return false;
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_box;
  ccd.support2 = support_cube;
  ccd.max_iterations = 64;
  ccd.epa_tolerance = 1e-5;
  // Separating-axis early outs before GJK: the box's own axes (the cube's support along a
  // box axis a is hc * |a|_1) and the world axes (the box's support there is ext). Either
  // separating proves the two apart; what neither separates goes to libccd.
  Vec3 reach_box;
  for (int i = 0; i < 3; ++i) reach_box[i] = b.half[i] + hc * b.axes.col(i).cwiseAbs().sum();
  const Vec3 reach_world = ext.array() + hc;
  CcdBox box_obj{&b, Vec3::Zero(), 0};
  CcdBox cube_obj{nullptr, Vec3::Zero(), hc};
  // A cell's sphere (plus a voxel's reach) against the box: its distance from the box.
  auto sphere_clear = [&](const Cell& c) {
    const Vec3 q = b.axes.transpose() * (c.centre.cast<double>() - b.centre);
    return (q.cwiseAbs() - b.half).cwiseMax(0.0).norm() > c.radius + inflate;
  };
  auto voxel_hits = [&](const Voxel& v) {
    const Vec3 q = b.axes.transpose() * (v.p.cast<double>() - b.centre);
    const Vec3 a = q.cwiseAbs();
    if ((a.array() > b.half.array() + inflate).any()) return false;  // clear of the box
    if ((a.array() <= b.half.array()).all()) return true;            // centre inside the box
    if ((a.array() > reach_box.array()).any()) return false;
    if (((v.p.cast<double>() - b.centre).cwiseAbs().array() > reach_world.array()).any()) return false;
    cube_obj.cube_centre = v.p.cast<double>();
    return ccdGJKIntersect(&box_obj, &cube_obj, &ccd) != 0;
  };
  // The C spheres first in floats over the packed arrays, a chunk of cells at a time (no
  // branches, so it vectorises: every C cell is tested for every box of every candidate
  // verified); the 10 um margin only ever keeps more cells, and the double test after it
  // lets the same cells through to their B children as before.
  constexpr std::size_t kChunk = 64;
  // (The box in plain floats: with the matrix and vectors read through Eigen inside the loop it
  // stayed scalar, "control flow in loop".)
  const Eigen::Matrix3f rt = b.axes.transpose().cast<float>();
  const float r00 = rt(0, 0), r01 = rt(0, 1), r02 = rt(0, 2), r10 = rt(1, 0), r11 = rt(1, 1), r12 = rt(1, 2),
              r20 = rt(2, 0), r21 = rt(2, 1), r22 = rt(2, 2);
  const float bx = static_cast<float>(b.centre.x()), by = static_cast<float>(b.centre.y()),
              bz = static_cast<float>(b.centre.z());
  const float hx = static_cast<float>(b.half.x()), hy = static_cast<float>(b.half.y()),
              hz = static_cast<float>(b.half.z());
  const float reach_f = static_cast<float>(inflate) + 1e-5f;
  // How far a point at coordinate t along a box axis lies outside the slab |t| <= half:
  // max(|t| - half, 0), written (o + |o|) / 2, which is exactly that (doubling and halving are
  // exact; a negative o gives 0) and which the vectoriser takes (max or a select it does not).
  auto outside = [](float t, float half) {
    const float o = std::abs(t) - half;
    return (o + std::abs(o)) * 0.5f;
  };
  const std::size_t n_c = h.c.size();
  for (std::size_t c0 = 0; c0 < n_c; c0 += kChunk) {
    const std::size_t nk = std::min(kChunk, n_c - c0);
    std::uint8_t near[kChunk];
    const float* cx = h.c_x.data() + c0;
    const float* cy = h.c_y.data() + c0;
    const float* cz = h.c_z.data() + c0;
    const float* cr = h.c_r.data() + c0;
    for (std::size_t k = 0; k < nk; ++k) {
      const float dx = cx[k] - bx, dy = cy[k] - by, dz = cz[k] - bz;
      const float o0 = outside(r00 * dx + r01 * dy + r02 * dz, hx);
      const float o1 = outside(r10 * dx + r11 * dy + r12 * dz, hy);
      const float o2 = outside(r20 * dx + r21 * dy + r22 * dz, hz);
      const float out2 = ((0.0f + o0 * o0) + o1 * o1) + o2 * o2;
      const float reach = cr[k] + reach_f;
      near[k] = out2 <= reach * reach;
    }
    for (std::size_t k = 0; k < nk; ++k) {
      if (!near[k] || sphere_clear(h.c[c0 + k])) continue;
      const Cell& c = h.c[c0 + k];
      // The same sphere test on the B children: a voxel cube farther than its half diagonal
      // from the box cannot touch it, so skipping those B cells changes no answer.
      for (std::int32_t bi = c.first; bi < c.first + c.count; ++bi) {
        const Cell& bcell = h.b[bi];
        if (sphere_clear(bcell)) continue;
        for (std::int32_t i = bcell.a_first; i < bcell.a_first + bcell.a_count; ++i)
          if (voxel_hits(m.voxels[h.order[i]])) return true;
      }
    }
  }
  return false;
}

}  // namespace

bool hand_collides_quick(const std::array<Box, 3>& boxes, const VoxelModel& m, int palm_samples) {
  for (const Box& b : boxes)
    if (box_hits_desk(b, m.table_z)) return true;
  return axis_hits_solid(boxes[2], m, palm_samples);
}

bool hand_collides(const std::array<Box, 3>& boxes, const VoxelModel& m, const Hierarchy& h) {
  return hand_collides(boxes, boxes, m, h);
}

bool hand_collides(const std::array<Box, 3>& hand, const std::array<Box, 3>& boxes, const VoxelModel& m,
                   const Hierarchy& h) {
  // Cheapest rejections first. The desk: a few multiplies per box (a fifth of the rejections).
  for (const Box& b : hand)
    if (box_hits_desk(b, m.table_z)) return true;
  // Then a box whose centre line along the approach crosses the solid model certainly
  // collides (three quarters of the rejections). The palm first, walked from its front face
  // back, then the fingers from the tips: the object sits in front of the palm and between
  // the fingertips, so the first solid cell is usually met within a few lookups.
  for (int k : {2, 0, 1})
    if (axis_hits_solid(boxes[k], m, std::numeric_limits<int>::max())) return true;
  for (const Box& b : boxes)
    if (box_hits_voxels(b, m, h)) return true;
  return false;
}

Pose3 flange_from_hand(const GripperModel& g, const HandPose& pose) {
  Pose3 t = Pose3::Identity();
  t.linear() = pose.rotation();
  t.translation() = pose.centre + (g.pad_length / 2 - g.flange_to_tip) * pose.approach;
  return t;
}

}  // namespace magpie::grasp
