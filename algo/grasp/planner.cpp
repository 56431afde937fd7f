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

// Eigen's Vector3f::dot term for term: a0 b0 + (a1 b1 + a2 b2) (its unrolled reduction
// splits the three terms 1 + 2), so dots over the split coordinate arrays give exactly the floats
// the vectors gave.
inline float dot3(float a0, float a1, float a2, float b0, float b1, float b2) { return a0 * b0 + (a1 * b1 + a2 * b2); }

}  // namespace

double finger_clearance(double h, const Vec3& x) {
  const double grid = std::max(0.6 * h, 0.002);
  return std::max(grid, 0.5 * h * (std::abs(x.x()) + std::abs(x.y()) + std::abs(x.z())) + 0.1 * h);
}

double approach_opening(const GripperModel& g, double h, const Vec3& x, double width, double margin) {
  return std::min(g.max_opening, width + 2 * finger_clearance(h, x) + 2 * std::max(0.0, margin));
}

// Per-pad contact counts and normal sums over the voxels added so far (see generate()).
// pressed: of them, those within area_band of the pad's extreme (pressed_of), for F1.
struct GraspPlanner::ContactSums {
  int count[2] = {0, 0};
  int pressed[2] = {0, 0};
  double nx[2] = {0, 0}, nu[2] = {0, 0}, nv[2] = {0, 0};
  template <class SideOf, class PressedOf>
  void add(const Local& l, const SideOf& side_of, const PressedOf& pressed_of) {
    bool at_minus, at_plus;
    side_of(l, at_minus, at_plus);
    count[0] += at_minus, count[1] += at_plus;
    pressed[0] += at_minus & pressed_of(l, 0), pressed[1] += at_plus & pressed_of(l, 1);
    const double w[2] = {double(at_minus), double(at_plus)};
    const double n_x = l.nx, n_u = l.nu, n_v = l.nv;
    for (int side = 0; side < 2; ++side) nx[side] += w[side] * n_x, nu[side] += w[side] * n_u, nv[side] += w[side] * n_v;
  }
};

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
  scene_.desk_top_z = m.table_z;  // the desk that closes the model's unseen bottom keeps the arm off it too
  p_ = p;
  if (!(p.contact_band > 0 && p.contact_band <= 2 && p.area_band > 0 && p.area_band <= p.contact_band))
    return Error::make(Err::out_of_range, "planner: contact_band %g, area_band %g voxels: need 0 < area <= contact <= 2",
                       p.contact_band, p.area_band);
  cos_cone_ = std::cos(deg2rad(p.contact_cone_deg));
  cos_seat_ = std::cos(deg2rad(p.max_patch_lean_deg));
  if (!(p.max_seat_turn_deg >= 0 && p.max_seat_turn_deg < 90))
    return Error::make(Err::out_of_range, "planner: max_seat_turn_deg %g outside [0, 90)", p.max_seat_turn_deg);
  cos_turn_ = std::cos(deg2rad(p.max_seat_turn_deg));
  turn_angle_ = deg2rad(p.max_seat_turn_deg);
  L_ = robot.gripper->max_opening;
  // Every seed samples the same angles: sin and cos once per plan, not once per seed.
  // With an even count, sample k + n/2 is exactly the opposite approach (negated, not
  // recomputed): generate() relies on that to share one footprint between the two.
  const int n_approach = p.approach_samples, half = n_approach % 2 == 0 ? n_approach / 2 : n_approach;
  for (int k = 0; k < half; ++k) {
    const double phi = 2 * kPi * k / n_approach;
    approach_cos_[k] = std::cos(phi);
    approach_sin_[k] = std::sin(phi);
    if (half != n_approach) approach_cos_[k + half] = -approach_cos_[k], approach_sin_[k + half] = -approach_sin_[k];
  }
  nbest_ = 0;
  stats_ = PlanStats{};
  cursor_ = 0;
  ncand_ = nheap_ = 0;
  overflow_ = false;
  const std::size_t n = m.voxels.size();
  for (std::span<Local>* dst : {&core_, &ring_}) {
    auto a = uninit_array<Local>(arena, n);
    if (!a) return a.error();
    *dst = *a;
  }
  auto footprint = uninit_array<Contact>(arena, n);
  if (!footprint) return footprint.error();
  footprint_ = *footprint;
  for (std::span<std::int32_t>* dst : {&ring_in_, &ring_mask_}) {
    auto a = uninit_array<std::int32_t>(arena, n);
    if (!a) return a.error();
    *dst = *a;
  }
  for (std::span<float>* dst : {&ring_x_, &ring_u_, &ring_v_}) {
    auto a = uninit_array<float>(arena, n);
    if (!a) return a.error();
    *dst = *a;
  }
  auto solid = uninit_array<std::int32_t>(arena, SolidCount::size(m));  // build() writes every entry
  if (!solid) return solid.error();
  solid_.build(m, *solid);
  const std::size_t n_c = h.c.size();
  for (std::span<std::int32_t>* dst : {&c_hit_, &c_hits_}) {
    auto a = uninit_array<std::int32_t>(arena, n_c);
    if (!a) return a.error();
    *dst = *a;
  }
  for (std::span<float>* dst : {&a_px_, &a_py_, &a_pz_, &a_nx_, &a_ny_, &a_nz_}) {
    auto a = uninit_array<float>(arena, h.order.size());
    if (!a) return a.error();
    *dst = *a;
  }
  for (std::size_t i = 0; i < h.order.size(); ++i) {
    const Voxel& vx = m.voxels[h.order[i]];
    a_px_[i] = vx.p.x(), a_py_[i] = vx.p.y(), a_pz_[i] = vx.p.z();
    a_nx_[i] = vx.n.x(), a_ny_[i] = vx.n.y(), a_nz_[i] = vx.n.z();
  }
  if (p.check_bounds) {
    for (std::span<std::int32_t>* dst : {&b_of_, &c_of_}) {
      auto a = arena.alloc_array<std::int32_t>(n);
      if (!a) return a.error();
      *dst = *a;
      std::fill(dst->begin(), dst->end(), -1);
    }
    for (std::size_t ci = 0; ci < n_c; ++ci)
      for (std::int32_t bi = h.c[ci].first; bi < h.c[ci].first + h.c[ci].count; ++bi)
        for (std::int32_t i = h.b[bi].a_first; i < h.b[bi].a_first + h.b[bi].a_count; ++i) {
          b_of_[h.order[i]] = bi;
          c_of_[h.order[i]] = static_cast<std::int32_t>(ci);
        }
    stats_.bound_margin = std::numeric_limits<double>::infinity();
  }
  if (!p.census.empty() && (p.census.size() < n || !p.exhaustive))
    return Error::make(Err::bad_argument, "planner: the census is for exhaustive search, an entry per voxel");
  if (p.exhaustive) return ok_status();  // candidates are verified as they are made
  const std::size_t max_cand = n * static_cast<std::size_t>(p.approach_samples);
  auto cands = uninit_array<Candidate>(arena, max_cand);
  if (!cands) return cands.error();
  cands_ = *cands;
  auto heap = uninit_array<Entry>(arena, max_cand + n + h.b.size() + h.c.size());
  if (!heap) return heap.error();
  heap_ = *heap;
  for (std::size_t i = 0; i < h.c.size(); ++i) push({cell_bound(h.c[i]), 0, static_cast<std::int32_t>(i)});
  return ok_status();
}

// The seat may turn a candidate's closing axis from its seed's line x by at most
// max_seat_turn_deg (generate() rejects larger turns): its chord |seat - x| = 2 sin(turn / 2),
// used by palm_certain. The factor and the 1e-9 cover rounding (the seat is normalised from
// float normal sums).
double GraspPlanner::seat_slack() const {
  return std::sqrt(std::max(0.0, 2 * (1 - cos_turn_))) * (1 + 1e-9) + 1e-9;
}

// A lower bound on F2 over every grasp line through a point within `radius` of q with a
// direction within angle `cone` of x. For a line through p along d, with r = com - p:
//   d_axis = |z_up . (d x r)| = |d . w|, w = r x z_up   (where the centre lies on it drops out),
//   |com - centre| >= |d x r|                           (com's distance from the line),
// so F2 >= 0.5 min(1, |d . w| / L) + 0.5 min(1, |d x r| / L). With r0 = com - q, w0 = r0 x z_up:
//   |d x r| >= |d x r0| - radius >= |r0| sin(max(0, a - cone)) - radius, a = angle(x, +-r0) <= 90
//     (the angle between d and the line of r0 is at least a - cone, and at most 90);
//   |d . w| >= |d . w0| - radius >= |w0| sin(max(0, b - cone)) - radius, b = asin(|x . w0| / |w0|)
//     (|w - w0| = |(q - p) x z_up| <= radius; the angle to the plane normal to w0 is
//     1-Lipschitz in the direction).
// min(1, .) and the weights are monotone. F1 and F3 are >= 0 and bounded apart from the line,
// so this is all a seed's or a cell's bound needs. The cone is enlarged by 1e-6 rad (rounding of
// the seat test in generate() and of float normals) and the result rounded down before the
// float cast, so a stored key never exceeds the bound.
float GraspPlanner::f2_lower(const Vec3& q, const Vec3& x_in, double cone, double radius) const {
  const Vec3 com = m_->mass.com, x = x_in.normalized();
  const Vec3 r0 = com - q, w0 = r0.cross(Vec3::UnitZ());
  const double t = cone + 1e-6;
  const double a = std::atan2(x.cross(r0).norm(), std::abs(x.dot(r0)));
  const double wn = w0.norm();
  const double b = wn > 0 ? std::asin(std::min(1.0, std::abs(x.dot(w0)) / wn)) : 0.0;
  const double d_line = r0.norm() * std::sin(std::clamp(a - t, 0.0, kPi / 2)) - radius;
  const double d_axis = wn * std::sin(std::clamp(b - t, 0.0, kPi / 2)) - radius;
  const double f2 = 0.5 * clamp01(d_axis / L_) + 0.5 * clamp01(d_line / L_);
  return static_cast<float>(std::max(0.0, p_.w2 * f2 * (1 - 1e-9) - 1e-6));
}

float GraspPlanner::cell_bound(const Cell& c) const {
  // Every seed line of the cell passes through a voxel within `radius` of the centre with a
  // direction within `cone` of -normal, and the seat turns it by at most max_seat_turn.
  return f2_lower(c.centre.cast<double>(), -c.normal.cast<double>(), double(c.cone) + turn_angle_, c.radius);
}

float GraspPlanner::seed_bound(const Voxel& v) const {
  // The seed's own line, turned by the seat at most max_seat_turn.
  return f2_lower(v.p.cast<double>(), -v.n.cast<double>(), turn_angle_, 0.0);
}

double GraspPlanner::f3_lower(const HandPose& pose) const {
  if (p_.manip_bound == nullptr) return 0;
  const double w = reach_upper_bound(*robot_.arm, *robot_.base, scene_, *p_.manip_bound,
                                     flange_from_hand(*robot_.gripper, pose));
  // Stored as a float below: rounded down a little so the float never exceeds the bound.
  return std::max(0.0, 1 - std::min(1.0, w / p_.manip_ref) - 1e-6);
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
                                         const Vec2& c_plus, double& hold_weight) const {
  // The pads' friction must carry the weight the way the emulator's judge demands on the true
  // mesh: tangential load and the torque about the grasp axis on the friction ellipse,
  //   (f_t / 2 mu N)^2 + (tau / mu N (rho- + rho+))^2 <= hold_limit^2,
  // rho = mean distance of a pad's contact voxels from their centroid; and the torque across
  // the axis (tilting) within N times the patches' extents in the direction it tips. A drill
  // held far from its centre of mass twists out of the fingers however large the pads are;
  // F2 only prefers short arms, this rejects the ones that cannot hold.
  // With `pull` > 0 the same holds for the weight plus a horizontal pull of that size at the
  // centre of mass along pull_dir and pull_spread_deg either side of it (see PlannerParams).
  const VoxelModel& m = *m_;
  const GripperModel& g = *robot_.gripper;
  const double weight = m.mass.mass * 9.81, normal = p_.grip_force > 0 ? p_.grip_force : g.max_force;
  const Vec3 yaxis = zaxis.cross(x);
  double rho[2] = {0, 0};
  int count[2] = {0, 0};
  for (const Contact& k : contacts) {
    rho[k.side] += (Vec2(k.y, k.z) - (k.side == 0 ? c_minus : c_plus)).norm();
    ++count[k.side];
  }
  // A lone 5 mm voxel still presses a small square: its own mean radius is 0.38 h.
  const double self = 0.38 * m.h;
  const double lever = rho[0] / count[0] + rho[1] / count[1] + 2 * self / std::sqrt(double(count[0] + count[1]));
  // `hold_weight`: the largest weight [N] every test would still pass with the same pull (for a
  // grasp that passes, at least the model's): each test is quadratic in the weight w (the loads
  // are linear in it), the tilt's capacity taken in the direction it tips at the model's weight.
  hold_weight = 1e9;
  auto largest_within = [](double a, double b, double c) {  // largest w with a w^2 + b w + c <= 0
    if (a <= 1e-18) return b > 1e-18 ? -c / b : 1e9;
    const double disc = b * b - 4 * a * c;
    return disc < 0 ? 0.0 : (-b + std::sqrt(disc)) / (2 * a);
  };
  const Vec3 down(0, 0, -1), r = m.mass.com - centre, rxd = r.cross(down);
  const Vec3 t1 = down - down.dot(x) * x;
  const double a1 = x.dot(rxd);
  const Vec3 p1 = rxd - a1 * x;
  const double k1 = 2 * p_.friction * normal, k2 = p_.friction * normal * lever;
  const int n_loads = p_.pull > 0 ? 4 : 1;  // the weight alone, then with the pull at -spread, 0, +spread
  const double base_angle = std::atan2(p_.pull_dir.y(), p_.pull_dir.x()), spread = deg2rad(p_.pull_spread_deg);
  for (int load = 0; load < n_loads; ++load) {
    Vec3 f(0, 0, -weight), pull = Vec3::Zero();
    if (load > 0) {
      const double a = base_angle + (load - 2) * spread;
      pull = p_.pull * Vec3(std::cos(a), std::sin(a), 0);
      f += pull;
    }
    const Vec3 tau = (m.mass.com - centre).cross(f);
    const double tau_axis = std::abs(tau.dot(x));
    const Vec3 tau_perp = tau - tau.dot(x) * x;
    const double tilt = tau_perp.norm();
    // (The weight alone in the closed form it always had, so a plan without a pull is unchanged.)
    const double f_t = load == 0 ? weight * std::sqrt(std::max(0.0, 1 - x.z() * x.z())) : (f - f.dot(x) * x).norm();
    const double rt = f_t / (2 * p_.friction * normal), rr = tau_axis / (p_.friction * normal * lever);
    const double limit = load == 0 ? p_.hold_limit : p_.pull_limit;
    if (rt * rt + rr * rr > limit * limit) return false;
    const Vec3 t0 = pull - pull.dot(x) * x, rxp = r.cross(pull);
    const double a0 = x.dot(rxp);
    hold_weight = std::min(hold_weight, largest_within(t1.squaredNorm() / (k1 * k1) + a1 * a1 / (k2 * k2),
                                                       2 * t1.dot(t0) / (k1 * k1) + 2 * a1 * a0 / (k2 * k2),
                                                       t0.squaredNorm() / (k1 * k1) + a0 * a0 / (k2 * k2) - limit * limit));
    if (tilt <= 1e-12) continue;
    const Vec3 d3 = x.cross(tau_perp / tilt);
    const Vec2 dir(d3.dot(yaxis), d3.dot(zaxis));
    double ext[2][2] = {{0, 0}, {0, 0}};  // [pad][+dir, -dir]
    for (const Contact& k : contacts) {
      const double t = (Vec2(k.y, k.z) - (k.side == 0 ? c_minus : c_plus)).dot(dir);
      ext[k.side][0] = std::max(ext[k.side][0], t);
      ext[k.side][1] = std::max(ext[k.side][1], -t);
    }
    const double tilt_capacity = normal * std::min(ext[0][0] + ext[1][1], ext[0][1] + ext[1][0]);
    if (tilt > p_.tilt_limit * tilt_capacity) return false;
    const Vec3 p0 = rxp - a0 * x;
    const double cap = p_.tilt_limit * tilt_capacity;
    hold_weight = std::min(hold_weight, largest_within(p1.squaredNorm(), 2 * p1.dot(p0), p0.squaredNorm() - cap * cap));
  }
  return true;
}

// Which C cells' bounding spheres meet the cylinder of `line` (c_hit_), all at once from their
// packed spheres: a loop the compiler vectorises. A float test with a 10 um margin only ever
// keeps more cells; the voxel test in gather() decides. The distance across the line is taken
// as |q|^2 - (q . x)^2 rather than from the two axes across it: one dot product instead of
// three, and few enough constants to stay in registers (with sixteen SSE registers the
// three-axis loop spilled). Its rounding (about 1e-8 m^2 here) is far inside the margin's
// (at least 8e-7 m^2 on the squared reach), so the same cells pass.
void GraspPlanner::cull_cells(const Line& line) {
  const std::size_t n_c = c_hit_.size();
  const float xa = line.x.x(), xb = line.x.y(), xc = line.x.z(), px = line.p.x(), py = line.p.y(),
              pz = line.p.z(), x_lo = line.x_lo, x_hi = line.x_hi;
  const float reach0 = static_cast<float>(line.rho_cell) + 1e-5f;
  const float* cx = h_->c_x.data();
  const float* cy = h_->c_y.data();
  const float* cz = h_->c_z.data();
  const float* cr = h_->c_r.data();
  std::int32_t* hit = c_hit_.data();
  for (std::size_t i = 0; i < n_c; ++i) {
    const float qx = cx[i] - px, qy = cy[i] - py, qz = cz[i] - pz, r = cr[i] + 1e-5f;
    const float along = qx * xa + qy * xb + qz * xc;
    const float across2 = (qx * qx + qy * qy + qz * qz) - along * along;
    const float reach = reach0 + r;
    hit[i] = (along >= x_lo - r) & (along <= x_hi + r) & (across2 <= reach * reach);
  }
}

// The voxels within reach of some footprint of `line`, in Hierarchy::order (the order matters:
// the contact sums in generate() are floating point). The C cells are culled by their bounding
// spheres; the A voxels of the cells kept are all tested, four at a time, rather than culled
// again by B cell: measured on the cracker box, the B cull (vectorised the same way) tested 40 %
// fewer voxels but its runs of hit cells mispredicted more branches than that saved.
GraspPlanner::Gathered GraspPlanner::gather(const Line& line) {
  const Hierarchy& h = *h_;
  Gathered gv;
  gv.ring_first = ring_.size();
  // The C cells first: a cell whose bounding sphere misses the cylinder holds nothing to
  // gather (walking the C cells rather than the dense grid: a diagonal line's grid box is ~20k
  // cells; the C cells are a few hundred).
  cull_cells(line);
  const std::size_t n_c = h.c.size();
  const float xa = line.x.x(), xb = line.x.y(), xc = line.x.z(), ua = line.u.x(), ub = line.u.y(), uc = line.u.z(),
              va = line.v.x(), vb = line.v.y(), vc = line.v.z(), px = line.p.x(), py = line.p.y(), pz = line.p.z(),
              x_lo = line.x_lo, x_hi = line.x_hi;
  const float rp2 = line.rho_pad * line.rho_pad, rc2 = line.rho_core * line.rho_core;
  // Counts and extents in locals, not in gv (the return slot, in memory: the extents' min and
  // max would wait on a store and a load every voxel).
  std::size_t ncore = 0, ring_first = ring_.size();
  float core_min = gv.core_min, core_max = gv.core_max;
  // One stretch of Hierarchy::order at a time: the voxels of a run of consecutive hit C cells
  // (their ranges follow each other), in chunks of kChunk.
  auto gather_range = [&](std::int32_t first, std::int32_t end) {
    constexpr std::int32_t kChunk = 64;
    // Local arrays: the compiler sees they alias nothing, so the test loop vectorises.
    float tx[kChunk], tu[kChunk], tv[kChunk], core_off[kChunk];
    std::int32_t kept[kChunk], in_core[kChunk], kept_list[kChunk];
    for (std::int32_t a0 = first; a0 < end; a0 += kChunk) {
      const std::int32_t na = std::min(kChunk, end - a0);
      const float* ax = a_px_.data() + a0;
      const float* ay = a_py_.data() + a0;
      const float* az = a_pz_.data() + a0;
      const float* nx = a_nx_.data() + a0;
      const float* ny = a_ny_.data() + a0;
      const float* nz = a_nz_.data() + a0;
      // The cylinder test and the line-frame position for every voxel, kept or not: no
      // branches, four voxels at a time. (The normal only for those kept, below: a third of
      // those tested on the cracker box, and a loop with fewer constants than registers.)
      for (std::int32_t k = 0; k < na; ++k) {
        const float qx = ax[k] - px, qy = ay[k] - py, qz = az[k] - pz;
        const float xl = dot3(qx, qy, qz, xa, xb, xc), qu = dot3(qx, qy, qz, ua, ub, uc),
                    qv = dot3(qx, qy, qz, va, vb, vc);
        const float r2 = qu * qu + qv * qv;
        tx[k] = xl, tu[k] = qu, tv[k] = qv;
        kept[k] = !(xl < x_lo) & !(xl > x_hi) & !(r2 > rp2);
        in_core[k] = r2 <= rc2;
        core_off[k] = r2 <= rc2 ? 0.0f : kInf;  // for the core's extent: x + 0 is x
      }
      // The kept ones in order (indices stored unconditionally, the count advanced by the
      // test), then each copied out with its normal in the line frame into both the core and
      // the ring, only the count of its own advanced (no branch on core or ring, which follows
      // the surface): the core in order from the front of core_, the ring from the back of
      // ring_ down (ring_first..end is then the reverse of the order met, as ring_footprint()
      // and the contact sums have it). Neither write runs past its array: a kept voxel not yet
      // counted leaves room for itself in both.
      std::int32_t nk = 0;
      for (std::int32_t k = 0; k < na; ++k) {
        kept_list[nk] = k;
        nk += kept[k];
      }
      for (std::int32_t j = 0; j < nk; ++j) {
        const std::int32_t k = kept_list[j];
        const Local l{tx[k], tu[k], tv[k], dot3(nx[k], ny[k], nz[k], xa, xb, xc), dot3(nx[k], ny[k], nz[k], ua, ub, uc),
                      dot3(nx[k], ny[k], nz[k], va, vb, vc)};
        core_[ncore] = l;
        const std::size_t r = ring_first - 1;
        ring_[r] = l;
        ring_x_[r] = tx[k], ring_u_[r] = tu[k], ring_v_[r] = tv[k];
        ncore += in_core[k];
        ring_first -= 1 - in_core[k];
        core_min = std::min(core_min, tx[k] + core_off[k]);
        core_max = std::max(core_max, tx[k] - core_off[k]);
      }
    }
  };
  // The hit cells listed in order (indices stored unconditionally, the count advanced by the
  // test: no branch per cell, a tenth of them are hit), then their voxels a run of consecutive
  // cells at a time.
  std::int32_t* hits = c_hits_.data();
  std::size_t nh = 0;
  for (std::size_t ci = 0; ci < n_c; ++ci) {
    hits[nh] = static_cast<std::int32_t>(ci);
    nh += c_hit_[ci];
  }
  for (std::size_t j = 0; j < nh;) {
    std::int32_t ci = hits[j];
    const std::int32_t first = h.c[ci].a_first;
    std::int32_t end = first + h.c[ci].a_count;
    for (++j; j < nh && hits[j] == ci + 1 && h.c[ci + 1].a_first == end; ++j) end += h.c[++ci].a_count;
    gather_range(first, end);
  }
  gv.ncore = ncore, gv.ring_first = ring_first, gv.core_min = core_min, gv.core_max = core_max;
  return gv;
}

std::size_t GraspPlanner::ring_footprint(const Gathered& gv, float c, float s, float hl, float hw, float& xmin,
                                         float& xmax) {
  const std::size_t first = gv.ring_first, end = ring_.size();
  const float* u = ring_u_.data();
  const float* v = ring_v_.data();
  std::int32_t* in = ring_mask_.data();
  // The pad rectangle |z| <= l/2, |y| <= w/2 in the approach's frame, for every ring voxel:
  // no branches, so it vectorises.
  for (std::size_t i = first; i < end; ++i) {
    const float zl = c * u[i] + s * v[i];
    const float yl = s * u[i] - c * v[i];
    in[i] = (std::abs(zl) <= hl) & (std::abs(yl) <= hw);
  }
  // The members in order (indices stored unconditionally, the count advanced by the test),
  // then the footprint's extent over them alone (about 40 % of the ring; min and max do not
  // depend on the order).
  std::size_t n = 0;
  std::int32_t* out = ring_in_.data();
  for (std::size_t i = first; i < end; ++i) {
    out[n] = static_cast<std::int32_t>(i);
    n += in[i];
  }
  float lo = gv.core_min, hi = gv.core_max;
  const float* x = ring_x_.data();
  for (std::size_t j = 0; j < n; ++j) {
    lo = std::min(lo, x[out[j]]);
    hi = std::max(hi, x[out[j]]);
  }
  xmin = lo, xmax = hi;
  return n;
}

void GraspPlanner::generate(std::int32_t a) {
  const VoxelModel& m = *m_;
  const GripperModel& g = *robot_.gripper;
  const Voxel& seed = m.voxels[a];
  ++stats_.seeds;
  seed_ = a;
  if (!p_.census.empty()) p_.census[a].bound = seed_bound(seed);
  const Vec3 p = seed.p.cast<double>();
  const Vec3 x = -seed.n.cast<double>();  // close against the seed's normal
  // Where the line leaves the object: the opposite side must be within the opening.
  // Fingers open at least this much beyond the contacts (finger_clearance along a grid axis):
  // no candidate of this seed is wider than max_w, whatever its seat.
  const double clearance = std::max(0.6 * m.h, 0.002);
  const double max_w = g.max_opening - 2 * clearance;
  double t_last = 0;
  for (double t = 0.5 * m.h; t <= max_w + 2 * m.h; t += 0.5 * m.h) {
    if (m.solid(p + t * x)) t_last = t;
    else if (t - t_last > 1.5 * m.h) break;
  }
  if (t_last > max_w) return;

  // Gather the voxels in the cylinder around the line that some pad rotation could touch: a
  // voxel centre farther than the pad's half diagonal from the line is in no footprint.
  // Those within the pad's half width are in every footprint (the "core"); only the "ring"
  // between needs a per-approach test.
  const Vec3 u = x.unitOrthogonal(), v = x.cross(u);
  const float hl = static_cast<float>(g.pad_length / 2), hw = static_cast<float>(g.pad_width / 2);
  Line line;
  line.p = seed.p, line.x = x.cast<float>(), line.u = u.cast<float>(), line.v = v.cast<float>();
  line.rho_pad = std::sqrt(hl * hl + hw * hw) * 1.0001f, line.rho_core = std::min(hl, hw) * 0.999f;
  line.rho_cell = line.rho_pad + 0.5 * m.h;
  line.x_lo = static_cast<float>(t_last - max_w - m.h), line.x_hi = static_cast<float>(max_w + m.h);
  const Hierarchy& h = *h_;
  const Gathered gv = gather(line);
  const std::size_t ncore = gv.ncore, ring_first = gv.ring_first, ring_end = ring_.size();
  // Every footprint holds the core, so a core wider than the opening rules out every approach
  // of this seed at once (each pass below would find its footprint too wide; 17 % of the drill's
  // seeds): no turn bound, certificates or footprints for it.
  if (double(gv.core_max) - double(gv.core_min) > max_w) return;
  // How far the seat can turn the closing axis from x: it is the normalised sum of contact
  // normals (minus side negated), each within the contact cone of x, so it is no farther from
  // x than the farthest of them; every contact is among the gathered voxels.
  float cos_beta = 1;
  const float cos_cone = static_cast<float>(cos_cone_);
  auto steepest = [&](const Local& l) {
    const float c = std::abs(l.nx);
    cos_beta = c >= cos_cone ? std::min(cos_beta, c) : cos_beta;
  };
  for (std::size_t i = 0; i < ncore; ++i) steepest(core_[i]);
  for (std::size_t i = ring_first; i < ring_end; ++i) steepest(ring_[i]);
  // Nor farther than the largest turn a candidate may have (max_seat_turn_deg).
  const double turn = std::min(std::sqrt(std::max(0.0, 2 * (1 - double(cos_beta)))) * 1.001 + 1e-6,  // 2 sin(beta / 2)
                               seat_slack() * 1.001 + 1e-6);

  const double pad_area = g.pad_length * g.pad_width;
  const double voxel_area = m.h * m.h;
  const float band = static_cast<float>(p_.contact_band * m.h), area_band = static_cast<float>(p_.area_band * m.h);
  // Approaches k and k + n/2 are opposite (z -> -z, exactly: see start()). The pad footprint
  // |y| <= w/2, |z| <= l/2 is symmetric under that flip (y and z both change sign), so both
  // have the same footprint, width, contacts, F1, F2 and friction verdict (the contacts'
  // pad-plane coordinates and the tipping direction both change sign, their products do
  // not): compute them once and emit the candidates of both.
  const int n_approach = p_.approach_samples;
  const bool paired = n_approach % 2 == 0;
  const int n_pass = paired ? n_approach / 2 : n_approach;
  const Local* core = core_.data();
  const Local* ring = ring_.data();
  const std::int32_t* ring_in = ring_in_.data();
  Contact* foot = footprint_.data();
  float core_lo = std::numeric_limits<float>::quiet_NaN(), core_hi = core_lo;  // extent of core_sums
  float core_lo_area = core_lo, core_hi_area = core_lo;
  ContactSums core_sums;
  for (int k = 0; k < n_pass; ++k) {
    const double cp = approach_cos_[k], sp = approach_sin_[k];
    const Vec3 z = cp * u + sp * v;  // approach
    // From under the object is out (the desk is there); the opposite approach may still do.
    // With seen_only, an approach from the side nobody saw is out too.
    bool want[2] = {z.z() <= p_.max_approach_up && !(p_.seen_only && unseen_side(z)),
                    paired && -z.z() <= p_.max_approach_up && !(p_.seen_only && unseen_side(-z))};
    // An approach whose every candidate certainly collides (a surface voxel inside the palm
    // of all of them) is not built; exact, so both searches skip it.
    bool certain[2] = {false, false};
    for (int s = 0; s < 2; ++s)
      if (want[s] && palm_certain(p, x, s == 0 ? z : Vec3(-z), turn, max_w)) {
        certain[s] = true;
        ++stats_.certified;
        want[s] = p_.check_certificates;  // checking: built all the same, see below
      }
    if (!want[0] && !want[1]) continue;
    const float cpf = static_cast<float>(cp), spf = static_cast<float>(sp);
    float xmin, xmax;
    const std::size_t nr = ring_footprint(gv, cpf, spf, hl, hw, xmin, xmax);
    if (!(xmax >= xmin) || double(xmax) - double(xmin) > max_w) continue;
    // With the footprint known, where the palm's axis can be is known to within the seat's
    // turn: a side whose palm axis is certainly in the solid model collides (the palm's front
    // inside the object: most of what hand_collides_quick would find below), exact as above.
    bool by_axis[2] = {false, false};
    for (int s = 0; s < 2; ++s)
      if (want[s] && !certain[s] && palm_axis_certain(p, x, s == 0 ? z : Vec3(-z), turn, xmin, xmax, line.rho_pad)) {
        certain[s] = by_axis[s] = true;
        ++stats_.certified, ++stats_.axis_certified;
        want[s] = p_.check_certificates;
      }
    if (!want[0] && !want[1]) continue;
    // Contact voxels per pad (within contact_band of the pad's extreme, normal facing the pad):
    // their counts and normal sums here, their pad-plane (y, z) for the torsion estimate only
    // once a side has passed the early collision test (contacts_yz(), below).
    // Branch-free (which pad a voxel touches follows the surface, not a pattern the branch
    // predictor learns): every voxel is counted only if it is a contact; the sums add each
    // voxel's terms times 1 or 0, and adding a zero (of either sign) leaves a sum as it was, so
    // they are the sums over the contacts alone.
    const float lo_band = xmin + band, hi_band = xmax - band;
    auto side_of = [&](const Local& l, bool& at_minus, bool& at_plus) {
      at_minus = (l.x <= lo_band) & (l.nx <= -cos_cone);
      at_plus = !at_minus & (l.x >= hi_band) & (l.nx >= cos_cone);
    };
    const float lo_area = xmin + area_band, hi_area = xmax - area_band;
    auto pressed_of = [&](const Local& l, int side) { return side == 0 ? l.x <= lo_area : l.x >= hi_area; };
    // Patch normal sums in the (x, u, v) frame per pad, as plain doubles (small Eigen vectors
    // built per voxel went through memory here): the core's first, then the ring's members.
    // The core's part depends on the footprint only through its extent (lo_band, hi_band),
    // which most approaches of a seed share: kept from the last approach with the same extent,
    // the same additions in the same order, so the same sums.
    if (!(lo_band == core_lo && hi_band == core_hi && lo_area == core_lo_area && hi_area == core_hi_area)) {
      core_lo = lo_band, core_hi = hi_band, core_lo_area = lo_area, core_hi_area = hi_area;
      core_sums = ContactSums{};
      for (std::size_t i = 0; i < ncore; ++i) core_sums.add(core[i], side_of, pressed_of);
    }
    ContactSums sums = core_sums;
    for (std::size_t j = 0; j < nr; ++j) sums.add(ring[ring_in[j]], side_of, pressed_of);
    const int minus = sums.count[0], plus = sums.count[1];
    const double* snx = sums.nx;
    const double* snu = sums.nu;
    const double* snv = sums.nv;
    if (minus == 0 || plus == 0) continue;  // not antipodal: a pad would touch nothing it can hold
    const int n_want = int(want[0]) + int(want[1]);
    // Flat pads seat on a surface only when they are parallel to it: closing along one seed
    // voxel's normal (a few degrees of noise) touches the patch along an edge (3 degrees across
    // a 20 mm pad leave 1 mm of air, the pad's whole compliance). The closing axis is turned to
    // the two patches' mean normals; patches leaning further apart than max_patch_lean_deg
    // (not parallel faces) are no seat for parallel jaws.
    const Vec3 normal_m(snx[0], snu[0], snv[0]), normal_p(snx[1], snu[1], snv[1]);
    const Vec3 seat_l = (normal_p - normal_m).normalized();
    if (-normal_m.normalized().dot(seat_l) < cos_seat_ || normal_p.normalized().dot(seat_l) < cos_seat_) {
      stats_.weak += n_want;
      continue;
    }
    // A seat turned further than max_seat_turn_deg from the seed's line is not this seed's
    // candidate (the seed bounds allow only that much turn); a seed on those patches whose
    // normal is nearer the seat makes it.
    if (seat_l.x() < cos_turn_) {
      stats_.weak += n_want;
      continue;
    }
    const Vec3 seat = seat_l.x() * x + seat_l.y() * u + seat_l.z() * v;
    // The jaws close along `seat` now: the opening they need is the footprint's extent along
    // it (the footprint itself barely moves for a few degrees of turn).
    // (Core and ring each with their own min and max: two dependency chains, not one; the
    // min and max of a set do not depend on the order.)
    double smin_c = 1e9, smax_c = -1e9, smin_r = 1e9, smax_r = -1e9;
    const double sx = seat_l.x(), su = seat_l.y(), sv = seat_l.z();
    for (std::size_t i = 0; i < ncore; ++i) {
      const double s_i = sx * core[i].x + su * core[i].u + sv * core[i].v;
      smin_c = std::min(smin_c, s_i), smax_c = std::max(smax_c, s_i);
    }
    for (std::size_t j = 0; j < nr; ++j) {
      const Local& l = ring[ring_in[j]];
      const double s_i = sx * l.x + su * l.u + sv * l.v;
      smin_r = std::min(smin_r, s_i), smax_r = std::max(smax_r, s_i);
    }
    const double smin = std::min(smin_c, smin_r), smax = std::max(smax_c, smax_r);
    const double width = smax - smin;
    // The fingers open finger_clearance beyond the contacts along the seat the candidate closes
    // along (its float axis, as verify() builds the hand).
    const Vec3 seat_f = seat.cast<float>().cast<double>();
    const double open_extra = 2 * finger_clearance(m.h, seat_f);
    if (width + open_extra > g.max_opening) continue;
    stats_.candidates += n_want;
    const double area = std::min(sums.pressed[0], sums.pressed[1]) * voxel_area;
    const double f1 = 1 - clamp01(area / pad_area);
    const Vec3 centre = p + 0.5 * (smin + smax) * seat;
    double d_axis, d_line;
    line_terms(m.mass.com, centre, seat, d_axis, d_line);
    const double f2 = 0.5 * clamp01(d_axis / L_) + 0.5 * clamp01((m.mass.com - centre).norm() / L_);
    (void)d_line;
    const double key = p_.w1 * f1 + p_.w2 * f2;
    if (p_.check_bounds) {
      const double bs = seed_bound(seed), bb = cell_bound(h.b[b_of_[a]]), bc = cell_bound(h.c[c_of_[a]]);
      const float kf = static_cast<float>(key);  // the heap compares float keys
      stats_.bounds_checked += n_want;  // counted like stats_.candidates: once per approach kept
      stats_.seed_bound_broken += n_want * (kf < static_cast<float>(bs));
      stats_.cell_bound_broken += n_want * ((kf < static_cast<float>(bb)) + (kf < static_cast<float>(bc)));
      double d_axis0, d_line0;
      line_terms(m.mass.com, p, x, d_axis0, d_line0);
      stats_.line_bound_broken += n_want * (key < p_.w2 * (0.5 * clamp01(d_axis0 / L_) + 0.5 * clamp01(d_line0 / L_)));
      stats_.bound_margin = std::min(stats_.bound_margin, key - std::max({bs, bb, bc}));
    }
    // Hierarchical: F3 >= 0, so a candidate whose F1 + F2 already reaches the best grasp can
    // never be verified; skip the friction check and the heap (the bound only falls).
    if (!p_.exhaustive && key >= threshold()) continue;
    const Vec3 z_seat = (z - z.dot(seat) * seat).normalized();
    // Cheapest first: a side whose hand certainly collides (a box below the desk top, or the
    // palm's front in the object: 84-94 % of the sides that get this far on the cracker box,
    // the drill and the built-in bottle) is dropped before the friction check, F3's bound and
    // the heap. Exact: the same pose and boxes verify() builds, and hand_collides would say so.
    Candidate cand[2];
    bool alive[2] = {false, false};
    for (int s = 0; s < 2; ++s) {
      if (!want[s]) continue;
      const Vec3 zs = s == 0 ? z_seat : Vec3(-z_seat);
      // The seat turned the approach too: seen_only judges the approach the hand takes (the
      // mission's motions check that one; a mustard bottle's only grasp reached in from the
      // unseen side once seated).
      if (p_.seen_only && unseen_side(zs)) continue;
      cand[s] = Candidate{centre.cast<float>(), seat.cast<float>(), zs.cast<float>(), static_cast<float>(width),
                          static_cast<float>(f1), static_cast<float>(f2), 0.0f, 0.0f};
      const double opening = approach_opening(g, m.h, seat_f, cand[s].width, p_.approach_margin);
      alive[s] = certain[s] || !hand_collides_quick(hand_boxes(g, pose_of(cand[s]), opening, p_.pregrasp_back), m,
                                                     kQuickPalmSamples);
      if (!alive[s]) ++stats_.collisions, ++stats_.quick_collisions;
    }
    const int n_alive = int(alive[0]) + int(alive[1]);
    if (n_alive == 0) continue;
    // The contacts' pad-plane (y, z) and their sums per pad, in the order of the sums above.
    std::size_t nc = 0;
    double sy[2] = {0, 0}, sz[2] = {0, 0};
    auto contact_yz = [&](const Local& l) {
      bool at_minus, at_plus;
      side_of(l, at_minus, at_plus);
      const Contact f{spf * l.u - cpf * l.v, cpf * l.u + spf * l.v, at_minus ? 0 : 1};
      foot[nc] = f;
      nc += at_minus | at_plus;
      const double w[2] = {double(at_minus), double(at_plus)};
      const double fy = f.y, fz = f.z;
      for (int side = 0; side < 2; ++side) sy[side] += w[side] * fy, sz[side] += w[side] * fz;
    };
    for (std::size_t i = 0; i < ncore; ++i) contact_yz(core[i]);
    for (std::size_t j = 0; j < nr; ++j) contact_yz(ring[ring_in[j]]);
    double hold_weight = 0;
    if (!holds_against_gravity(seat, centre, z_seat, footprint_.first(nc), Vec2(sy[0], sz[0]) / minus,
                               Vec2(sy[1], sz[1]) / plus, hold_weight)) {
      stats_.weak += n_alive;
      stats_.heavy += n_alive;
      continue;
    }
    for (int s = 0; s < 2; ++s) {
      if (!alive[s]) continue;
      const Vec3 zs = s == 0 ? z_seat : Vec3(-z_seat);
      Candidate c = cand[s];
      c.hold_mass = static_cast<float>(std::min(hold_weight, 1e9) / 9.81);
      if (certain[s]) {  // only when checking certificates: it must collide
        stats_.certificate_broken += !hand_collides_on_way_in(c);
        ++stats_.certificate_checked;
        stats_.axis_certificate_checked += by_axis[s];
        continue;
      }
      if (p_.exhaustive) {
        verify(c);
        continue;
      }
      // The F3 bound of this approach joins the key: a candidate that cannot win even with
      // F3 at its bound never reaches the heap.
      c.F3_lb = static_cast<float>(f3_lower({centre, seat, zs}));
      const double key_s = key + p_.w3 * c.F3_lb;
      if (key_s >= threshold()) {
        ++stats_.bounded;
        continue;
      }
      if (ncand_ < cands_.size()) {
        cands_[ncand_] = c;
        push({static_cast<float>(key_s), 2, static_cast<std::int32_t>(ncand_)});
        ++ncand_;
      }
    }
  }
}

bool GraspPlanner::palm_certain(const Vec3& p, const Vec3& x, const Vec3& z, double turn, double max_w) const {
  // The candidates of seed p approaching along about z: closing along a seat within the turn
  // of x, approach z_seat (z made perpendicular to the seat), centre c = p + s seat with
  // |s| <= max_w / 2 (the seed voxel is in every footprint and the width fits max_w). Their
  // frames differ from (x, y0 = z x x, z) by |seat - x| <= turn, |z_seat - z| <= turn and
  // |y_h - y0| <= 2 turn. A voxel centre q whose palm coordinates stay inside the swept palm
  // box for all of them makes hand_collides report every one (a centre inside a box is a hit).
  const GripperModel& g = *robot_.gripper;
  const VoxelModel& m = *m_;
  constexpr double tol = 1e-4;  // float centres and axes of the stored candidates
  const double half_x = 0.5 * g.palm[0] - tol, half_y = 0.5 * g.palm[1] - tol;
  const double z_front = g.pad_length / 2 - g.finger_length - tol;
  const double z_back = g.pad_length / 2 - g.finger_length - g.palm[2] - p_.pregrasp_back + tol;
  if (turn >= 0.5) return false;
  const double d_min = -z_front / (1 - turn);
  const double d_max = std::min({-z_back / (1 + turn), half_y / (2 * turn), (half_x - 0.5 * max_w) / turn});
  const Vec3 y0 = z.cross(x);
  auto inside = [&](const Vec3& q) {
    const Vec3 d = q - p;
    const double r = d.norm() * turn;
    return std::abs(d.dot(x)) + r + 0.5 * max_w <= half_x && std::abs(d.dot(y0)) + 2 * r <= half_y &&
           d.dot(z) + r <= z_front && d.dot(z) - r >= z_back;
  };
  // Walk back from the palm's front along -z, in the seed's surface and a voxel either side;
  // once the walk has left the object (two steps of nothing but outside) it stops: giving up
  // only costs the shortcut, never a candidate.
  int empty_steps = 0;
  for (double dist = d_min; dist <= d_max && empty_steps < 2; dist += 0.5 * m.h) {
    const Vec3 q0 = p - dist * z;
    bool any = false;
    for (double off : {0.0, m.h, -m.h}) {
      const Eigen::Vector3i c = m.cell_of(q0 + off * x);
      const std::int32_t idx = m.at(c.x(), c.y(), c.z());
      any |= idx != kOutside;
      if (idx >= 0 && inside(m.voxels[idx].p.cast<double>())) return true;
    }
    empty_steps = any ? 0 : empty_steps + 1;
  }
  return false;
}

bool GraspPlanner::palm_axis_certain(const Vec3& p, const Vec3& x, const Vec3& z, double turn, float xmin,
                                     float xmax, double rho) const {
  // A candidate of this footprint closes along a seat within chord `turn` of x and is centred at
  // c = p + s seat, s = (smin + smax) / 2, the footprint's extent along the seat. A footprint
  // voxel l (|l.x| <= X = max(|xmin|, |xmax|), across the line within rho) has
  // |seat . l - l.x| <= turn rho + turn^2 X / 2 (sin <= chord, 1 - cos = chord^2 / 2), so s is
  // within that of s0 = (xmin + xmax) / 2 and c within that plus |s0| turn of c0 = p + s0 x;
  // the approach z_seat is within `turn` of z. A point of the palm's centre line at hand depth
  // zeta (where hand_collides samples it) is then within slack = that + |zeta| turn of
  // c0 + zeta z: if every point so near lies in solid cells, hand_collides reports the
  // candidate. Tolerance for the candidates' float centres and axes as in palm_certain.
  const GripperModel& g = *robot_.gripper;
  const VoxelModel& m = *m_;
  constexpr double tol = 1e-4;
  const double s0 = 0.5 * (double(xmin) + double(xmax));
  const double reach = std::max(std::abs(double(xmin)), std::abs(double(xmax)));
  const double base_slack = turn * rho + 0.5 * turn * turn * reach + std::abs(s0) * turn + tol;
  const Vec3 c0 = p + s0 * x;
  // The palm box's axis samples as hand_boxes and hand_collides place them: from the front
  // face back every half voxel. A sample whose box of half side `slack` (it holds the ball) has
  // only solid cells is solid for every candidate.
  const double front = g.pad_length / 2 - g.finger_length;
  const double back = front - g.palm[2] - p_.pregrasp_back;
  const double half = 0.5 * (front - back), mid = 0.5 * (front + back), step = 0.5 * m.h;
  const int n = static_cast<int>(std::floor(2 * half / step));
  for (int i = n; i >= 0 && n - i < kAxisSamples; --i) {
    const double zeta = mid - half + i * step;
    const double slack = base_slack + std::abs(zeta) * turn;
    const Vec3 q = c0 + zeta * z, r = Vec3::Constant(slack);
    if (solid_.all_solid(m.cell_of(q - r), m.cell_of(q + r))) return true;
  }
  return false;
}

bool GraspPlanner::hand_collides_on_way_in(const Candidate& c) const {
  // The hand as it comes in, its jaws at approach_opening, against the desk; against the model
  // grown by the approach margin, the fingers reaching in to the contacts' clearance
  // (hand_boxes_for_model). With no margin, the one hand at the width plus the clearance.
  const GripperModel& g = *robot_.gripper;
  const HandPose pose = pose_of(c);
  const double inner = c.width + 2 * finger_clearance(m_->h, pose.closing);
  const double opening = approach_opening(g, m_->h, pose.closing, c.width, p_.approach_margin);
  const auto hand = hand_boxes(g, pose, opening, p_.pregrasp_back);
  if (!(p_.approach_margin > 0)) return hand_collides(hand, *m_, *h_);
  return hand_collides(hand, hand_boxes_for_model(g, pose, inner, opening, p_.pregrasp_back, p_.approach_margin),
                       *m_, *h_);
}

void GraspPlanner::verify(const Candidate& c) {
  const GripperModel& g = *robot_.gripper;
  ++stats_.verified;
  const double fc = p_.w1 * c.F1 + p_.w2 * c.F2;
  // Hierarchical: a candidate that cannot beat the best grasp with F3 at its bound skips
  // collision and IK. Exhaustive evaluates every candidate in full: it is the reference.
  if (!p_.exhaustive && fc + p_.w3 * c.F3_lb >= threshold()) {
    ++stats_.bounded;
    return;
  }
  const HandPose pose = pose_of(c);
  if (hand_collides_on_way_in(c)) {
    ++stats_.collisions;
    return;
  }
  SeedCensus* census = p_.census.empty() ? nullptr : &p_.census[seed_];
  if (census) census->free_f12 = std::min(census->free_f12, static_cast<float>(fc));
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
  out.hold_mass = c.hold_mass;
  out.F = fc + p_.w3 * out.F3;
  if (census) census->best_f = std::min(census->best_f, static_cast<float>(out.F));
  if (p_.exhaustive && p_.manip_bound != nullptr) stats_.bound_broken += out.F3 < f3_lower(pose);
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
      const bool need_c = p_.scope == SeedScope::kept_c || p_.scope == SeedScope::kept_c_and_b;
      const bool need_b = p_.scope == SeedScope::kept_b || p_.scope == SeedScope::kept_c_and_b;
      if (need_c && !c.kept) continue;
      for (std::int32_t b = c.first; b < c.first + c.count; ++b) {
        if (need_b && !h_->b[b].kept) continue;
        const float key = cell_bound(h_->b[b]);
        if (key < threshold()) push({key, 1, b});
      }
    } else if (e.kind == 1) {
      ++stats_.cells_visited;
      const Cell& c = h_->b[e.index];
      // Seeds go on the heap by their own bound rather than being generated now: a seed is
      // generated only once everything with a lower bound (cells, seeds, candidates) has been
      // dealt with, by which time the best grasp may already prove it cannot win.
      for (std::int32_t i = c.a_first; i < c.a_first + c.a_count; ++i) {
        const std::int32_t a = h_->order[i];
        const float key = seed_bound(m_->voxels[a]);
        if (key < threshold()) push({key, 3, a});
      }
    } else if (e.kind == 3) {
      generate(e.index);
    } else {
      verify(cands_[e.index]);
    }
  }
  return StepState::done;
}

const char* GraspPlanner::reason() const {
  if (nbest_ > 0) return "";
  if (stats_.cut) return "deadline reached before any grasp was verified";
  if (stats_.candidates == 0 && stats_.certified == 0) return "no pair of opposite surfaces fits the gripper opening";
  // Certified approaches were never built, so whether they would have fitted is not known.
  if (stats_.candidates == 0)
    return "no pair of opposite surfaces fits the gripper opening where the palm would not meet the object";
  if (stats_.weak == stats_.candidates) return "the pads' friction cannot hold the object's weight in any candidate";
  // Some candidates clear of the object were dropped for the weight alone: a lighter object would
  // have had them (the mission's re-plan for a weighed mass ends here). Kept short: a mission's
  // error line carries it after the mass.
  if (stats_.heavy > 0 && stats_.unreachable == 0)
    return "each candidate collides or its pads cannot hold the object's weight";
  if (stats_.heavy > 0) return "each candidate collides, is out of reach or its pads cannot hold the weight";
  if (stats_.collisions > 0 && stats_.unreachable == 0) return "every candidate collides with the object or the desk";
  if (stats_.unreachable > 0) return "no collision-free candidate is reachable from an allowed base pose";
  return "no candidate passed the checks";
}

}  // namespace magpie::grasp
