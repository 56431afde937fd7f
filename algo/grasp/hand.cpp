#include "algo/grasp/hand.hpp"

#include <ccd/ccd.h>

#include <cmath>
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
  return {make(half_open, half_open + g.finger_thickness, -g.pad_width / 2, g.pad_width / 2, back - sweep, tip),
          make(-half_open - g.finger_thickness, -half_open, -g.pad_width / 2, g.pad_width / 2, back - sweep, tip),
          make(-g.palm[0] / 2, g.palm[0] / 2, -g.palm[1] / 2, g.palm[1] / 2, back - g.palm[2] - sweep, back)};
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

}  // namespace

bool hand_collides_quick(const std::array<Box, 3>& boxes, const VoxelModel& m, int palm_samples) {
  for (const Box& b : boxes)
    if (box_hits_desk(b, m.table_z)) return true;
  return axis_hits_solid(boxes[2], m, palm_samples);
}

bool hand_collides(const std::array<Box, 3>& boxes, const VoxelModel& m, const Hierarchy& h) {
  // Cheapest rejections first. The desk: a few multiplies per box (a fifth of the rejections).
  for (const Box& b : boxes)
    if (box_hits_desk(b, m.table_z)) return true;
  // Then a box whose centre line along the approach crosses the solid model certainly
  // collides (three quarters of the rejections). The palm first, walked from its front face
  // back, then the fingers from the tips: the object sits in front of the palm and between
  // the fingertips, so the first solid cell is usually met within a few lookups.
  for (int k : {2, 0, 1})
    if (axis_hits_solid(boxes[k], m, std::numeric_limits<int>::max())) return true;
  const double hc = 0.5 * m.h;
  const double inflate = hc * std::sqrt(3.0);
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_box;
  ccd.support2 = support_cube;
  ccd.max_iterations = 64;
  ccd.epa_tolerance = 1e-5;
  for (const Box& b : boxes) {
    // Broad phase: the box's world AABB against the model's bounds.
    Vec3 ext = Vec3::Zero();
    for (int i = 0; i < 3; ++i) ext += (b.axes.col(i) * b.half[i]).cwiseAbs();
    if (((b.centre - ext).array() > (m.hi.array() + hc)).any() ||
        ((b.centre + ext).array() < (m.lo.array() - hc)).any())
      continue;
    // Separating-axis early outs before GJK: the box's own axes (the cube's support along a
    // box axis a is hc * |a|_1) and the world axes (the box's support there is ext). Either
    // separating proves the two apart; what neither separates goes to libccd.
    Vec3 reach_box;
    for (int i = 0; i < 3; ++i) reach_box[i] = b.half[i] + hc * b.axes.col(i).cwiseAbs().sum();
    const Vec3 reach_world = ext.array() + hc;
    CcdBox box_obj{&b, Vec3::Zero(), 0};
    CcdBox cube_obj{nullptr, Vec3::Zero(), hc};
    for (const Cell& c : h.c) {
      // Sphere of the cell (plus a voxel's reach) against the box: distance from the box.
      const Vec3 qc = b.axes.transpose() * (c.centre.cast<double>() - b.centre);
      const Vec3 out = (qc.cwiseAbs() - b.half).cwiseMax(0.0);
      if (out.norm() > c.radius + inflate) continue;
      // The same sphere test on the B children: a voxel cube farther than its half diagonal
      // from the box cannot touch it, so skipping those B cells changes no answer.
      for (std::int32_t bi = c.first; bi < c.first + c.count; ++bi) {
        const Cell& bc = h.b[bi];
        const Vec3 qb = b.axes.transpose() * (bc.centre.cast<double>() - b.centre);
        if ((qb.cwiseAbs() - b.half).cwiseMax(0.0).norm() > bc.radius + inflate) continue;
        for (std::int32_t i = bc.a_first; i < bc.a_first + bc.a_count; ++i) {
          const Voxel& v = m.voxels[h.order[i]];
          const Vec3 q = b.axes.transpose() * (v.p.cast<double>() - b.centre);
          const Vec3 a = q.cwiseAbs();
          if ((a.array() > b.half.array() + inflate).any()) continue;  // clear of the box
          if ((a.array() <= b.half.array()).all()) return true;        // centre inside the box
          if ((a.array() > reach_box.array()).any()) continue;
          if (((v.p.cast<double>() - b.centre).cwiseAbs().array() > reach_world.array()).any()) continue;
          cube_obj.cube_centre = v.p.cast<double>();
          if (ccdGJKIntersect(&box_obj, &cube_obj, &ccd)) return true;
        }
      }
    }
  }
  return false;
}

Pose3 flange_from_hand(const GripperModel& g, const HandPose& pose) {
  Pose3 t = Pose3::Identity();
  t.linear() = pose.rotation();
  t.translation() = pose.centre + (g.pad_length / 2 - g.flange_to_tip) * pose.approach;
  return t;
}

}  // namespace magpie::grasp
