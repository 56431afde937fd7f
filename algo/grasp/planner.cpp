#include "algo/grasp/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::grasp {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

double clamp01(double v) { return v < 0 ? 0 : (v > 1 ? 1 : v); }

// F2 terms for a grasp line through p along x: the weight's moment arm about the line and
// the distance of the centre of mass from the line (a lower bound on |com - P1|).
void line_terms(const Vec3& com, const Vec3& p, const Vec3& x, double& d_axis, double& d_line) {
  const Vec3 c = x.cross(com - p);
  d_axis = std::abs(c.z());
  d_line = c.norm();
}

}  // namespace

Status GraspPlanner::start(const VoxelModel& m, const Hierarchy& h, const Robot& robot, const Scene& scene,
                           const PlannerParams& p, Arena& arena) {
  if (p.manip_ref <= 0) return Error::make(Err::config, "planner: manip_ref must be > 0");
  if (p.top_k < 1 || p.top_k > kMaxK) return Error::make(Err::out_of_range, "planner: top_k %d outside [1, %d]", p.top_k, kMaxK);
  if (p.approach_samples < 1 || p.approach_samples > kMaxApproach)
    return Error::make(Err::out_of_range, "planner: approach_samples %d outside [1, %d]", p.approach_samples,
                       kMaxApproach);
  m_ = &m;
  h_ = &h;
  robot_ = robot;
  scene_ = scene;
  p_ = p;
  cos_cone_ = std::cos(deg2rad(p.contact_cone_deg));
  cos_seat_ = std::cos(deg2rad(p.max_patch_lean_deg));
  L_ = robot.gripper->max_opening;
  // Every seed samples the same angles: sin and cos once per plan, not once per seed.
  for (int k = 0; k < p.approach_samples; ++k) {
    const double phi = 2 * kPi * k / p.approach_samples;
    approach_cos_[k] = std::cos(phi);
    approach_sin_[k] = std::sin(phi);
  }
  nbest_ = 0;
  stats_ = PlanStats{};
  cursor_ = 0;
  ncand_ = nheap_ = 0;
  overflow_ = false;
  const std::size_t n = m.voxels.size();
  auto local = arena.alloc_array<Local>(n);
  if (!local) return local.error();
  local_ = *local;
  auto footprint = arena.alloc_array<Contact>(n);
  if (!footprint) return footprint.error();
  footprint_ = *footprint;
  if (p.exhaustive) return ok_status();  // candidates are verified as they are made
  const std::size_t max_cand = n * static_cast<std::size_t>(p.approach_samples);
  auto cands = arena.alloc_array<Candidate>(max_cand);
  if (!cands) return cands.error();
  cands_ = *cands;
  auto heap = arena.alloc_array<Entry>(max_cand + h.b.size() + h.c.size());
  if (!heap) return heap.error();
  heap_ = *heap;
  for (std::size_t i = 0; i < h.c.size(); ++i) push({cell_bound(h.c[i]), 0, static_cast<std::int32_t>(i)});
  return ok_status();
}

float GraspPlanner::cell_bound(const Cell& c) const {
  // Every seed line of the cell passes within `radius` of the centre with a direction within
  // `cone` of -normal; both F2 distances are 1-Lipschitz in the point and |com - p| in the
  // direction, so they shrink by at most `slack`.
  const Vec3 com = m_->mass.com, centre = c.centre.cast<double>();
  double d_axis, d_line;
  line_terms(com, centre, -c.normal.cast<double>(), d_axis, d_line);
  const double r = c.radius, slack = r + std::min(2.0, double(c.cone)) * ((com - centre).norm() + r);
  const double f2 = 0.5 * clamp01((d_axis - slack) / L_) + 0.5 * clamp01((d_line - slack) / L_);
  return static_cast<float>(p_.w2 * f2);
}

float GraspPlanner::seed_bound(const Voxel& v) const {
  double d_axis, d_line;
  line_terms(m_->mass.com, v.p.cast<double>(), -v.n.cast<double>(), d_axis, d_line);
  return static_cast<float>(p_.w2 * (0.5 * clamp01(d_axis / L_) + 0.5 * clamp01(d_line / L_)));
}

double GraspPlanner::threshold() const {
  // Prune against the BEST grasp so far, not the k-th: the bound becomes finite at the first
  // feasible grasp (almost every candidate collides or is out of reach, so waiting for k of
  // them checked nearly everything). Rank 1 stays exactly the optimum; ranks 2..k are the best
  // of what was verified on the way (best effort).
  return nbest_ == 0 ? std::numeric_limits<double>::infinity() : best_[0].F;
}

void GraspPlanner::push(Entry e) {
  if (nheap_ >= heap_.size()) {
    overflow_ = true;  // cannot happen with the sizes in start(); kept as a guard
    return;
  }
  std::size_t i = nheap_++;
  heap_[i] = e;
  while (i > 0) {
    const std::size_t parent = (i - 1) / 2;
    if (heap_[parent].key <= heap_[i].key) break;
    std::swap(heap_[parent], heap_[i]);
    i = parent;
  }
}

GraspPlanner::Entry GraspPlanner::pop() {
  Entry top = heap_[0];
  heap_[0] = heap_[--nheap_];
  std::size_t i = 0;
  for (;;) {
    const std::size_t l = 2 * i + 1, r = l + 1;
    std::size_t s = i;
    if (l < nheap_ && heap_[l].key < heap_[s].key) s = l;
    if (r < nheap_ && heap_[r].key < heap_[s].key) s = r;
    if (s == i) break;
    std::swap(heap_[s], heap_[i]);
    i = s;
  }
  return top;
}

bool GraspPlanner::holds_against_gravity(const Vec3& x, const Vec3& centre, const Vec3& zaxis,
                                         std::span<const Contact> contacts, const Vec2& c_minus,
                                         const Vec2& c_plus) const {
  // The pads' friction must carry the weight the way the emulator's judge demands on the true
  // mesh: tangential load and the torque about the grasp axis on the friction ellipse,
  //   (f_t / 2 mu N)^2 + (tau / mu N (rho- + rho+))^2 <= hold_limit^2,
  // rho = mean distance of a pad's contact voxels from their centroid; and the torque across
  // the axis (tilting) within N times the patches' extents in the direction it tips. A drill
  // held far from its centre of mass twists out of the fingers however large the pads are;
  // F2 only prefers short arms, this rejects the ones that cannot hold.
  const VoxelModel& m = *m_;
  const GripperModel& g = *robot_.gripper;
  const double weight = m.mass.mass * 9.81, normal = p_.grip_force > 0 ? p_.grip_force : g.max_force;
  const Vec3 yaxis = zaxis.cross(x);
  const Vec3 tau = (m.mass.com - centre).cross(Vec3(0, 0, -weight));
  const double tau_axis = std::abs(tau.dot(x));
  const Vec3 tau_perp = tau - tau.dot(x) * x;
  const double tilt = tau_perp.norm();
  Vec2 dir = Vec2::Zero();
  if (tilt > 1e-12) {
    const Vec3 d3 = x.cross(tau_perp / tilt);
    dir = Vec2(d3.dot(yaxis), d3.dot(zaxis));
  }
  double rho[2] = {0, 0}, ext[2][2] = {{0, 0}, {0, 0}};  // [pad][+dir, -dir]
  int count[2] = {0, 0};
  for (const Contact& k : contacts) {
    const int side = k.side;
    const Vec2 q = Vec2(k.y, k.z) - (side == 0 ? c_minus : c_plus);
    rho[side] += q.norm();
    ++count[side];
    const double t = q.dot(dir);
    ext[side][0] = std::max(ext[side][0], t);
    ext[side][1] = std::max(ext[side][1], -t);
  }
  // A lone 5 mm voxel still presses a small square: its own mean radius is 0.38 h.
  const double self = 0.38 * m.h;
  const double lever = rho[0] / count[0] + rho[1] / count[1] + 2 * self / std::sqrt(double(count[0] + count[1]));
  const double f_t = weight * std::sqrt(std::max(0.0, 1 - x.z() * x.z()));
  const double rt = f_t / (2 * p_.friction * normal), rr = tau_axis / (p_.friction * normal * lever);
  if (rt * rt + rr * rr > p_.hold_limit * p_.hold_limit) return false;
  const double tilt_capacity = normal * std::min(ext[0][0] + ext[1][1], ext[0][1] + ext[1][0]);
  return tilt <= p_.tilt_limit * tilt_capacity;
}

void GraspPlanner::generate(std::int32_t a) {
  const VoxelModel& m = *m_;
  const GripperModel& g = *robot_.gripper;
  const Voxel& seed = m.voxels[a];
  ++stats_.seeds;
  const Vec3 p = seed.p.cast<double>();
  const Vec3 x = -seed.n.cast<double>();  // close against the seed's normal
  // Where the line leaves the object: the opposite side must be within the opening.
  // Fingers open this much beyond the contacts: more than half a voxel cube, so the contact
  // voxels themselves are not a collision.
  const double clearance = std::max(0.6 * m.h, 0.002);
  const double max_w = g.max_opening - 2 * clearance;
  double t_last = 0;
  for (double t = 0.5 * m.h; t <= max_w + 2 * m.h; t += 0.5 * m.h) {
    if (m.solid(p + t * x)) t_last = t;
    else if (t - t_last > 1.5 * m.h) break;
  }
  if (t_last > max_w) return;

  // Gather the voxels in the cylinder around the line that any pad rotation could touch.
  const Vec3 u = x.unitOrthogonal(), v = x.cross(u);
  const double rho = std::hypot(g.pad_length / 2, g.pad_width / 2) + 0.5 * m.h;
  const double x_lo = t_last - max_w - m.h, x_hi = max_w + m.h;
  // Walk the C cells rather than the dense grid: a cell whose bounding sphere misses the
  // cylinder holds nothing to gather (a diagonal line's grid box is ~20k cells; the C cells
  // are a few hundred). min/max/count below do not depend on the gathering order.
  std::size_t nl = 0;
  const Hierarchy& h = *h_;
  for (const Cell& c : h.c) {
    const Vec3 qc = c.centre.cast<double>() - p;
    const double xc = qc.dot(x), r = c.radius + 1e-6;
    if (xc < x_lo - r || xc > x_hi + r) continue;
    const double uc = qc.dot(u), vc = qc.dot(v);
    if (std::sqrt(uc * uc + vc * vc) > rho + r) continue;
    // Same test on the C cell's B children (their A ranges tile the C range in order, so
    // the gathered list is the same, just with fewer voxels tested).
    for (std::int32_t bi = c.first; bi < c.first + c.count; ++bi) {
      const Cell& b = h.b[bi];
      const Vec3 qb = b.centre.cast<double>() - p;
      const double xb = qb.dot(x), rb = b.radius + 1e-6;
      if (xb < x_lo - rb || xb > x_hi + rb) continue;
      const double ub = qb.dot(u), vb = qb.dot(v);
      if (std::sqrt(ub * ub + vb * vb) > rho + rb) continue;
      for (std::int32_t i = b.a_first; i < b.a_first + b.a_count; ++i) {
        const std::int32_t vi = h.order[i];
        const Vec3 q = m.voxels[vi].p.cast<double>() - p;
        const double xl = q.dot(x);
        if (xl < x_lo || xl > x_hi) continue;
        const double qu = q.dot(u), qv = q.dot(v);
        if (qu * qu + qv * qv > rho * rho) continue;
        local_[nl++] = {static_cast<float>(xl), static_cast<float>(qu), static_cast<float>(qv),
                        static_cast<double>(m.voxels[vi].n.cast<double>().dot(x)), vi};
      }
    }
  }

  const double pad_area = g.pad_length * g.pad_width;
  const double voxel_area = m.h * m.h;
  const double half_length = g.pad_length / 2, half_width = g.pad_width / 2;
  for (int k = 0; k < p_.approach_samples; ++k) {
    const double cp = approach_cos_[k], sp = approach_sin_[k];
    const Vec3 z = cp * u + sp * v;  // approach
    if (z.z() > p_.max_approach_up) continue;
    if (p_.seen_only && unseen_side(z)) continue;
    // Pad footprint |y| <= pad_width/2, |z| <= pad_length/2 in the plane across the line.
    // One pass keeps the footprint's voxels (their pad-plane y, z) and the extent along x.
    double xmin = 1e9, xmax = -1e9;
    std::size_t nf = 0;
    // Locals, not g's fields: the stores into footprint below would otherwise make the
    // compiler reload them every iteration (this loop is a quarter of the planning time).
    const Local* loc = local_.data();
    Contact* foot = footprint_.data();
    for (std::size_t i = 0; i < nl; ++i) {
      const double zl = cp * loc[i].u + sp * loc[i].v;
      if (std::abs(zl) > half_length) continue;
      const double yl = sp * loc[i].u - cp * loc[i].v;
      if (std::abs(yl) > half_width) continue;
      xmin = std::min<double>(xmin, loc[i].x);
      xmax = std::max<double>(xmax, loc[i].x);
      foot[nf++] = {yl, zl, static_cast<std::int32_t>(i)};
    }
    if (!(xmax >= xmin) || xmax - xmin > max_w) continue;
    // Contact voxels per pad, with their pad-plane (y, z) sums for the torsion estimate;
    // compacted in place (side set) for holds_against_gravity.
    int minus = 0, plus = 0;
    Vec2 sum_m = Vec2::Zero(), sum_p = Vec2::Zero();
    Vec3 normal_m = Vec3::Zero(), normal_p = Vec3::Zero();
    std::size_t nc = 0;
    for (std::size_t i = 0; i < nf; ++i) {
      Contact f = footprint_[i];
      const Local& l = local_[f.side];
      const double nx = l.nx;
      if (l.x <= xmin + m.h && nx <= -cos_cone_) {
        ++minus, sum_m += Vec2(f.y, f.z);
        normal_m += m.voxels[l.voxel].n.cast<double>();
        f.side = 0;
        footprint_[nc++] = f;
      } else if (l.x >= xmax - m.h && nx >= cos_cone_) {
        ++plus, sum_p += Vec2(f.y, f.z);
        normal_p += m.voxels[l.voxel].n.cast<double>();
        f.side = 1;
        footprint_[nc++] = f;
      }
    }
    if (minus == 0 || plus == 0) continue;  // not antipodal: a pad would touch nothing it can hold
    // Flat pads seat on a surface only when they are parallel to it: closing along one seed
    // voxel's normal (a few degrees of noise) touches the patch along an edge (3 degrees across
    // a 20 mm pad leave 1 mm of air, the pad's whole compliance). The closing axis is turned to
    // the two patches' mean normals; patches leaning further apart than max_patch_lean_deg
    // (not parallel faces) are not a seat for parallel jaws.
    const Vec3 seat = (normal_p - normal_m).normalized();
    if (-normal_m.normalized().dot(seat) < cos_seat_ || normal_p.normalized().dot(seat) < cos_seat_) {
      ++stats_.weak;
      continue;
    }
    // The jaws close along `seat` now: the opening they need is the footprint's extent along
    // it (the footprint itself barely moves for a few degrees of turn).
    const double sx = seat.dot(x), su = seat.dot(u), sv = seat.dot(v);
    double smin = 1e9, smax = -1e9;
    for (std::size_t i = 0; i < nl; ++i) {
      const Local& l = local_[i];
      if (std::abs(cp * l.u + sp * l.v) > half_length || std::abs(sp * l.u - cp * l.v) > half_width) continue;
      const double s_l = sx * l.x + su * l.u + sv * l.v;
      smin = std::min(smin, s_l);
      smax = std::max(smax, s_l);
    }
    const double width = smax - smin;
    if (width > max_w) continue;
    ++stats_.candidates;
    const double area = std::min(minus, plus) * voxel_area;
    const double f1 = 1 - clamp01(area / pad_area);
    const Vec3 centre = p + 0.5 * (smin + smax) * seat;
    double d_axis, d_line;
    line_terms(m.mass.com, centre, seat, d_axis, d_line);
    const double f2 = 0.5 * clamp01(d_axis / L_) + 0.5 * clamp01((m.mass.com - centre).norm() / L_);
    (void)d_line;
    const double key = p_.w1 * f1 + p_.w2 * f2;
    // Hierarchical: F3 >= 0, so a candidate whose F1 + F2 already reaches the best grasp can
    // never be verified; skip the friction check and the heap (the bound only falls).
    if (!p_.exhaustive && key >= threshold()) continue;
    const Vec3 z_seat = (z - z.dot(seat) * seat).normalized();
    if (!holds_against_gravity(seat, centre, z_seat, footprint_.first(nc), sum_m / minus, sum_p / plus)) {
      ++stats_.weak;
      continue;
    }
    Candidate c{centre.cast<float>(), seat.cast<float>(), z_seat.cast<float>(), static_cast<float>(width),
                static_cast<float>(f1), static_cast<float>(f2)};
    if (p_.exhaustive) {
      verify(c);
    } else if (ncand_ < cands_.size()) {
      cands_[ncand_] = c;
      push({static_cast<float>(key), 2, static_cast<std::int32_t>(ncand_)});
      ++ncand_;
    }
  }
}

void GraspPlanner::verify(const Candidate& c) {
  const GripperModel& g = *robot_.gripper;
  ++stats_.verified;
  const double fc = p_.w1 * c.F1 + p_.w2 * c.F2;
  // Hierarchical: a candidate that cannot beat the best grasp whatever F3 is skips collision
  // and IK. Exhaustive evaluates every candidate in full: it is the reference.
  if (!p_.exhaustive && fc >= threshold()) return;
  HandPose pose{c.center.cast<double>(), c.closing.cast<double>(), c.approach.cast<double>()};
  const double clearance = std::max(0.6 * m_->h, 0.002);
  const auto boxes = hand_boxes(g, pose, c.width + 2 * clearance, p_.pregrasp_back);
  if (hand_collides(boxes, *m_, *h_)) {
    ++stats_.collisions;
    return;
  }
  const Pose3 grasp = flange_from_hand(g, pose);
  Pose3 pre = grasp;
  pre.translation() -= p_.pregrasp_back * pose.approach;
  auto reach = best_reach(*robot_.arm, *robot_.base, scene_, grasp, pre, nullptr, p_.ik);
  if (!reach) {
    ++stats_.unreachable;
    return;
  }
  Grasp out;
  out.center = pose.centre;
  out.approach = pose.approach;
  out.closing = pose.closing;
  out.width = c.width;
  out.F1 = c.F1;
  out.F2 = c.F2;
  out.F3 = 1 - clamp01(reach->manipulability / p_.manip_ref);
  out.F = fc + p_.w3 * out.F3;
  out.base = reach->base;
  out.joints = reach->q;
  if (nbest_ >= p_.top_k && out.F >= best_[nbest_ - 1].F) return;  // not in the top k

  // Non-maximum suppression: one grasp per neighbourhood, the better one wins.
  const double cos_nms = std::cos(deg2rad(p_.nms_angle_deg));
  auto similar = [&](const Grasp& a) {
    return (a.center - out.center).norm() < p_.nms_distance && a.approach.dot(out.approach) > cos_nms &&
           std::abs(a.closing.dot(out.closing)) > cos_nms;
  };
  for (int i = 0; i < nbest_; ++i)
    if (similar(best_[i]) && best_[i].F <= out.F) return;
  int w = 0;
  for (int i = 0; i < nbest_; ++i)
    if (!similar(best_[i])) best_[w++] = best_[i];
  nbest_ = w;
  int pos = nbest_;
  while (pos > 0 && best_[pos - 1].F > out.F) --pos;
  if (pos >= p_.top_k) return;
  for (int i = std::min(nbest_, p_.top_k - 1); i > pos; --i) best_[i] = best_[i - 1];
  best_[pos] = out;
  nbest_ = std::min(nbest_ + 1, p_.top_k);
}

StepState GraspPlanner::step(const Budget& budget) {
  if (m_ == nullptr) return StepState::failed;
  if (p_.exhaustive) {
    while (cursor_ < m_->voxels.size()) {
      if (budget.expired()) return StepState::running;
      generate(static_cast<std::int32_t>(cursor_++));
    }
    return StepState::done;
  }
  while (nheap_ > 0) {
    if (budget.expired()) return StepState::running;
    if (heap_[0].key >= threshold()) {
      nheap_ = 0;  // everything left is provably no better than the best grasp
      break;
    }
    const Entry e = pop();
    if (e.kind == 0) {
      ++stats_.cells_visited;
      const Cell& c = h_->c[e.index];
      for (std::int32_t b = c.first; b < c.first + c.count; ++b) {
        const float key = cell_bound(h_->b[b]);
        if (key < threshold()) push({key, 1, b});
      }
    } else if (e.kind == 1) {
      ++stats_.cells_visited;
      const Cell& c = h_->b[e.index];
      for (std::int32_t i = c.a_first; i < c.a_first + c.a_count; ++i) {
        const std::int32_t a = h_->order[i];
        if (seed_bound(m_->voxels[a]) < threshold()) generate(a);
      }
    } else {
      verify(cands_[e.index]);
    }
  }
  return StepState::done;
}

const char* GraspPlanner::reason() const {
  if (nbest_ > 0) return "";
  if (stats_.cut) return "deadline reached before any grasp was verified";
  if (stats_.candidates == 0) return "no pair of opposite surfaces fits the gripper opening";
  if (stats_.weak == stats_.candidates) return "the pads' friction cannot hold the object's weight in any candidate";
  if (stats_.collisions > 0 && stats_.unreachable == 0) return "every candidate collides with the object or the desk";
  if (stats_.unreachable > 0) return "no collision-free candidate is reachable from an allowed base pose";
  return "no candidate passed the checks";
}

}  // namespace magpie::grasp
