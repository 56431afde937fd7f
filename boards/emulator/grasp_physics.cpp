#include "boards/emulator/grasp_physics.hpp"

#include <algorithm>
#include <cmath>

#include "algo/mesh/mass_properties.hpp"
#include "boards/emulator/polygon_clip.hpp"

namespace magpie::emu {

Pose3 hand_to_world(const HandPose& h) {
  const Vec3 z = h.approach.normalized();
  Vec3 x = h.closing - h.closing.dot(z) * z;
  if (x.norm() < 1e-9) x = z.unitOrthogonal();  // closing parallel to approach: any valid frame
  x.normalize();
  Pose3 t = Pose3::Identity();
  t.linear().col(0) = x;
  t.linear().col(1) = z.cross(x);
  t.linear().col(2) = z;
  t.translation() = h.center;
  return t;
}

HandPose hand_pose_of(const Pose3& t) {
  HandPose h;
  h.center = t.translation();
  h.closing = t.linear().col(0);
  h.approach = t.linear().col(2);
  return h;
}

const char* grasp_reason_name(GraspReason r) {
  switch (r) {
    case GraspReason::holds: return "holds";
    case GraspReason::too_wide: return "too_wide";
    case GraspReason::collision: return "collision";
    case GraspReason::no_contact: return "no_contact";
    case GraspReason::slips_translation: return "slips_translation";
    case GraspReason::slips_rotation: return "slips_rotation";
  }
  return "?";
}

namespace {

// Hand-frame regions of the gripper (see the header's convention).
double finger_back_z(const GripperModel& g) { return 0.5 * g.pad_length - g.finger_length; }

AxisBox sweep_box(const GripperModel& g, double half_x) {
  return {Vec3(-half_x, -0.5 * g.pad_width, finger_back_z(g)), Vec3(half_x, 0.5 * g.pad_width, 0.5 * g.pad_length)};
}

AxisBox finger_box(const GripperModel& g, double inner_x, int side) {
  const double outer = inner_x + side * g.finger_thickness;
  return {Vec3(std::min(inner_x, outer), -0.5 * g.pad_width, finger_back_z(g)),
          Vec3(std::max(inner_x, outer), 0.5 * g.pad_width, 0.5 * g.pad_length)};
}

AxisBox palm_box(const GripperModel& g) {
  const double front = finger_back_z(g);
  return {Vec3(-0.5 * g.palm[0], -0.5 * g.palm[1], front - g.palm[2]), Vec3(0.5 * g.palm[0], 0.5 * g.palm[1], front)};
}

// Area and centroid of a polygon projected on the pad plane (y, z).
double projected_area(const ClipPoly& poly, Vec2* centroid_times_area) {
  double a2 = 0;
  Vec2 c = Vec2::Zero();
  const Vec2 o(poly.p[0].y(), poly.p[0].z());
  for (int i = 1; i + 1 < poly.n; ++i) {
    const Vec2 b(poly.p[i].y(), poly.p[i].z()), d(poly.p[i + 1].y(), poly.p[i + 1].z());
    const double cr = std::abs((b - o).x() * (d - o).y() - (b - o).y() * (d - o).x());
    a2 += cr;
    c += cr * (o + b + d) / 3.0;
  }
  *centroid_times_area = 0.5 * c;
  return 0.5 * a2;
}

// Integral of |p - c| over a 2D triangle, by midpoint subdivision until the pieces are under
// 0.5 mm (the distance has a cusp at c, so coarse pieces would underestimate it).
double radius_integral(const Vec2& a, const Vec2& b, const Vec2& d, const Vec2& c, int depth) {
  const double edge = std::max({(b - a).squaredNorm(), (d - b).squaredNorm(), (a - d).squaredNorm()});
  if (depth == 0 || edge < 0.5e-3 * 0.5e-3) {
    const double area = 0.5 * std::abs((b - a).x() * (d - a).y() - (b - a).y() * (d - a).x());
    return area * ((a + b + d) / 3.0 - c).norm();
  }
  const Vec2 ab = 0.5 * (a + b), bd = 0.5 * (b + d), da = 0.5 * (d + a);
  return radius_integral(a, ab, da, c, depth - 1) + radius_integral(ab, b, bd, c, depth - 1) +
         radius_integral(da, bd, d, c, depth - 1) + radius_integral(ab, bd, da, c, depth - 1);
}

// Moller-Trumbore: does the ray o + t dir (t > 0) cross triangle abc?
bool ray_hits(const Vec3& o, const Vec3& dir, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a, p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-15) return false;
  const double inv = 1.0 / det;
  const Vec3 s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return false;
  const Vec3 q = s.cross(e1);
  const double v = dir.dot(q) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(q) * inv > 0;
}

}  // namespace

void GraspPhysics::reserve(const mesh::Mesh& m) { v_.reserve(m.vertices.size()); }

void GraspPhysics::place(const mesh::Mesh& m, const Pose3& object_to_world, const Pose3& hand_to_world) {
  mesh_ = &m;
  const Pose3 hand_from_object = hand_to_world.inverse(Eigen::Isometry) * object_to_world;
  v_.resize(m.vertices.size());  // within the reserved capacity: no allocation
  for (std::size_t i = 0; i < m.vertices.size(); ++i) v_[i] = hand_from_object * m.vertices[i].cast<double>();
}

PadStops GraspPhysics::pad_stops(const GripperModel& g, double opening) const {
  PadStops s;
  if (!mesh_) return s;
  const AxisBox sweep = sweep_box(g, 0.5 * opening);
  double lo = 1e9, hi = -1e9;
  for (const auto& f : mesh_->faces) {
    const ClipPoly poly = clip_triangle(v_[f[0]], v_[f[1]], v_[f[2]], sweep);
    for (int i = 0; i < poly.n; ++i) {
      lo = std::min(lo, poly.p[i].x());
      hi = std::max(hi, poly.p[i].x());
    }
  }
  if (hi < lo) return s;
  // The +x pad closes from +opening/2 towards the centre and stops at the outermost material
  // on its side; likewise the -x pad. Material wholly on one side is met by that pad only.
  s.plus = hi >= 0;
  s.minus = lo <= 0;
  s.plus_x = s.plus ? hi : 0.0;
  s.minus_x = s.minus ? lo : 0.0;
  return s;
}

bool GraspPhysics::hand_collides(const GripperModel& g, double minus_x, double plus_x, double tol) const {
  if (!mesh_) return false;
  const AxisBox boxes[3] = {finger_box(g, minus_x - tol, -1), finger_box(g, plus_x + tol, +1), palm_box(g)};
  for (const auto& f : mesh_->faces)
    for (const auto& b : boxes)
      if (clip_triangle(v_[f[0]], v_[f[1]], v_[f[2]], b).n >= 3) return true;
  return false;
}

bool GraspPhysics::inside(const Vec3& p) const {
  if (!mesh_) return false;
  // Skewed directions so a ray rarely runs exactly through an edge of an axis-aligned mesh.
  const Vec3 dirs[3] = {Vec3(1, 0.2137, 0.1093).normalized(), Vec3(-0.1311, 1, 0.2719).normalized(),
                        Vec3(0.1733, -0.2411, 1).normalized()};
  int votes = 0;
  for (const Vec3& d : dirs) {
    int crossings = 0;
    for (const auto& f : mesh_->faces) crossings += ray_hits(p, d, v_[f[0]], v_[f[1]], v_[f[2]]) ? 1 : 0;
    votes += crossings % 2;
  }
  return votes >= 2;
}

PadContact GraspPhysics::patch(const GripperModel& g, double face_x, int side) const {
  PadContact pc;
  pc.touching = true;
  pc.face_x = face_x;
  // The slab of material the pad presses into: within kPadCompliance inward of its face.
  const double inner = face_x - side * kPadCompliance;
  const double eps = 1e-9;
  const AxisBox slab{Vec3(std::min(inner, face_x) - eps, -0.5 * g.pad_width, -0.5 * g.pad_length),
                     Vec3(std::max(inner, face_x) + eps, 0.5 * g.pad_width, 0.5 * g.pad_length)};
  double area = 0;
  Vec2 moment = Vec2::Zero();
  for (const auto& f : mesh_->faces) {
    const ClipPoly poly = clip_triangle(v_[f[0]], v_[f[1]], v_[f[2]], slab);
    if (poly.n < 3) continue;
    Vec2 cm;
    const double a = projected_area(poly, &cm);
    area += a;
    moment += cm;
  }
  pc.area = area;
  if (area < 1e-12) return pc;
  const Vec2 c = moment / area;
  pc.centre = Vec3(face_x, c.x(), c.y());
  double radius = 0;
  for (const auto& f : mesh_->faces) {
    const ClipPoly poly = clip_triangle(v_[f[0]], v_[f[1]], v_[f[2]], slab);
    for (int i = 1; i + 1 < poly.n; ++i)
      radius += radius_integral(Vec2(poly.p[0].y(), poly.p[0].z()), Vec2(poly.p[i].y(), poly.p[i].z()),
                                Vec2(poly.p[i + 1].y(), poly.p[i + 1].z()), c, 8);
  }
  pc.mean_radius = radius / area;
  return pc;
}

GraspVerdict GraspPhysics::judge(const GraspBody& body, const Pose3& object_to_world, const Pose3& hand_to_world,
                                 const GripperModel& g, double mu, double force, const GraspLoad& load) {
  GraspVerdict v;
  place(*body.mesh, object_to_world, hand_to_world);
  const double h = 0.5 * g.max_opening;

  // Too wide: material in the pads' path on both sides, at or beyond where the open pads are.
  {
    const AxisBox wide = sweep_box(g, h + g.finger_thickness);
    double lo = 1e9, hi = -1e9;
    for (const auto& f : mesh_->faces) {
      const ClipPoly poly = clip_triangle(v_[f[0]], v_[f[1]], v_[f[2]], wide);
      for (int i = 0; i < poly.n; ++i) {
        lo = std::min(lo, poly.p[i].x());
        hi = std::max(hi, poly.p[i].x());
      }
    }
    if (lo <= -h && hi >= h) {
      v.reason = GraspReason::too_wide;
      v.width = g.max_opening;
      return v;
    }
  }

  // The open hand must be clear of the object: no finger or palm through its surface, and
  // no finger or palm buried inside it.
  const Vec3 finger_mid(0, 0, 0.5 * (finger_back_z(g) + 0.5 * g.pad_length));
  const AxisBox palm = palm_box(g);
  if (hand_collides(g, -h, h, 0.0) || inside(finger_mid + Vec3(h + 0.5 * g.finger_thickness, 0, 0)) ||
      inside(finger_mid - Vec3(h + 0.5 * g.finger_thickness, 0, 0)) || inside(0.5 * (palm.lo + palm.hi))) {
    v.reason = GraspReason::collision;
    v.width = g.max_opening;
    return v;
  }

  const PadStops stops = pad_stops(g, g.max_opening);
  if (!stops.plus || !stops.minus) {
    v.reason = GraspReason::no_contact;
    v.width = stops.plus || stops.minus ? std::abs(stops.plus ? stops.plus_x : stops.minus_x) : 0.0;
    v.pads[0].touching = stops.minus;
    v.pads[1].touching = stops.plus;
    return v;
  }
  return hold(body, object_to_world, hand_to_world, g, stops.minus_x, stops.plus_x, mu, force, load);
}

GraspVerdict GraspPhysics::hold(const GraspBody& body, const Pose3& object_to_world, const Pose3& hand_to_world,
                                const GripperModel& g, double minus_x, double plus_x, double mu, double force,
                                const GraspLoad& load) const {
  GraspVerdict v;
  v.closes = true;
  v.width = plus_x - minus_x;
  v.pads[0] = patch(g, minus_x, -1);
  v.pads[1] = patch(g, plus_x, +1);
  if (v.pads[0].area < kMinPatchArea || v.pads[1].area < kMinPatchArea) {
    v.reason = GraspReason::no_contact;  // a finger, not its pad, or a point stops the closing
    return v;
  }

  // Load in the hand frame, about the midpoint of the two centres of pressure.
  const Mat3 r = hand_to_world.linear();
  const Vec3 f = r.transpose() * (body.mass * load.gravity + load.external);
  const Vec3 com = hand_to_world.inverse(Eigen::Isometry) * object_to_world * body.com;
  const Vec3 o = 0.5 * (v.pads[0].centre + v.pads[1].centre);
  const Vec3 axis = (v.pads[1].centre - v.pads[0].centre).normalized();
  const Vec3 f_t = f - f.dot(axis) * axis;
  const Vec3 tau = (com - o).cross(f);
  const double tau_axis = tau.dot(axis);
  const Vec3 tau_perp = tau - tau_axis * axis;

  v.tangential_load = f_t.norm();
  v.friction_capacity = 2.0 * mu * force;
  v.axis_torque = std::abs(tau_axis);
  v.torsion_capacity = mu * force * (v.pads[0].mean_radius + v.pads[1].mean_radius);

  // Tilting: the pressure centres shift apart across the patches, each by at most the patch
  // extent from its centre in the needed direction.
  v.tilt_torque = tau_perp.norm();
  if (v.tilt_torque > 1e-9) {
    const Vec3 dir3 = axis.cross(tau_perp / v.tilt_torque);
    const Vec2 dir = Vec2(dir3.y(), dir3.z()).normalized();
    double ext[2][2] = {{0, 0}, {0, 0}};  // [pad][+dir, -dir]
    for (int side = 0; side < 2; ++side) {
      const double face = v.pads[side].face_x, inner = face + (side == 0 ? 1 : -1) * kPadCompliance;
      const AxisBox slab{Vec3(std::min(inner, face) - 1e-9, -0.5 * g.pad_width, -0.5 * g.pad_length),
                         Vec3(std::max(inner, face) + 1e-9, 0.5 * g.pad_width, 0.5 * g.pad_length)};
      const Vec2 c(v.pads[side].centre.y(), v.pads[side].centre.z());
      for (const auto& fc : mesh_->faces) {
        const ClipPoly poly = clip_triangle(v_[fc[0]], v_[fc[1]], v_[fc[2]], slab);
        for (int i = 0; i < poly.n; ++i) {
          const double s = (Vec2(poly.p[i].y(), poly.p[i].z()) - c).dot(dir);
          ext[side][0] = std::max(ext[side][0], s);
          ext[side][1] = std::max(ext[side][1], -s);
        }
      }
    }
    v.tilt_capacity = force * std::min(ext[0][0] + ext[1][1], ext[0][1] + ext[1][0]);
  }

  const double rt = v.friction_capacity > 0 ? v.tangential_load / v.friction_capacity : 1e9;
  const double rr = v.torsion_capacity > 0 ? v.axis_torque / v.torsion_capacity : 1e9;
  v.load_ratio = std::sqrt(rt * rt + rr * rr);
  v.torque_margin = v.torsion_capacity * std::sqrt(std::max(0.0, 1.0 - rt * rt)) - v.axis_torque;
  if (rt > 1.0) v.reason = GraspReason::slips_translation;
  else if (v.load_ratio > 1.0 || (v.tilt_torque > 1e-9 && v.tilt_torque > v.tilt_capacity)) v.reason = GraspReason::slips_rotation;
  else v.reason = GraspReason::holds;
  v.holds = v.reason == GraspReason::holds;
  return v;
}

GraspVerdict judge_grasp(const mesh::Mesh& mesh, const Pose3& object_to_world, const HandPose& hand,
                         const GripperModel& gripper, double mass, double mu, double force, const GraspLoad& load) {
  GraspBody body;
  body.mesh = &mesh;
  body.mass = mass;
  if (auto mp = mesh::mass_properties_from_mass(mesh, mass); mp.ok()) {
    body.com = mp->com;
  } else {
    // An open sheet has no volume: fall back on the vertex centroid.
    for (const auto& p : mesh.vertices) body.com += p.cast<double>();
    if (!mesh.vertices.empty()) body.com /= static_cast<double>(mesh.vertices.size());
  }
  GraspPhysics physics;
  physics.reserve(mesh);
  return physics.judge(body, object_to_world, hand_to_world(hand), gripper, mu, force, load);
}

}  // namespace magpie::emu
