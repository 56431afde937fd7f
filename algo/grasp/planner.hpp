// Grasp search (the paper's §4): minimise F = w1 F1 + w2 F2 + w3 F3 over contact seeds P1,
// approach directions and base poses. Lower F is better; each term is in [0, 1]:
//   F1 = 1 - min(1, A / pad area), A = the smaller pad's pressed area (A voxels in the pad
//        rectangle, within area_band of the pad plane, normal facing the pad within a cone);
//   F2 = 0.5 min(1, d_axis / L) + 0.5 min(1, d_com / L), d_axis = the weight's moment arm about
//        the closing axis (|z_up . (x × (com - P1))|), d_com = |com - P1|, L = max opening;
//   F3 = 1 - min(1, w / w_ref), w = sqrt(det(J J^T)) at the grasp for the best allowed base pose.
// A candidate whose pads' friction cannot hold the weight (tangential slip and torsion about
// the grasp axis on the friction ellipse, estimated from the contact voxels) is infeasible.
// Both searches use the same candidates. Neither builds an approach whose every candidate
// certainly collides: a surface voxel lies inside the swept palm box of all of them, however
// far the seat can turn the closing axis (palm_certain; 95-99 % of candidates collide, most of
// them through the palm). A candidate whose hand certainly collides by hand_collides' cheapest
// tests (the desk, the palm's front in the object) is dropped as soon as its pose is known,
// before the friction check, F3 and the heap, in both searches (PlanStats::quick_collisions).
// Exhaustive evaluates every other candidate of every A voxel in full. Hierarchical is a branch and bound over C -> B -> A cells: a cell's bound on
// F2 (from its bounding sphere and normal cone; F1, F3 >= 0) orders the walk and prunes cells
// that cannot beat the current best; seeds enter the heap by their own F2 bound and are
// generated only when they come first; collision and IK run only on candidates whose F1 + F2
// could still win, F3 bounded below from the approach direction and position when a
// ManipBound table is given (F3 >= 0 otherwise). Both return the same best grasp (rank 1 is exact); the hierarchy's
// ranks 2..k are the best of the grasps it verified on the way, not necessarily the global
// 2nd..k-th (exhaustive's are).
// A resumable step(budget) machine; all working memory is in the arena given to start().
#pragma once
#include <limits>
#include <span>

#include "algo/core/arena.hpp"
#include "algo/core/budget.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/grasp/hand.hpp"
#include "algo/grasp/hierarchy.hpp"
#include "algo/grasp/reach.hpp"

namespace magpie::grasp {

// One seed's entry in PlannerParams::census (infinity: none).
struct SeedCensus {
  float bound = std::numeric_limits<float>::infinity();    // the hierarchy's key for the seed (F2 bound)
  float free_f12 = std::numeric_limits<float>::infinity(); // min F1 + F2 over candidates clear of collision
  float best_f = std::numeric_limits<float>::infinity();   // min F over those also reachable
};

// Which A voxels the hierarchical search takes as seeds. `all` (the default) keeps the search
// exact; the others are the paper's scope (§5: the A voxels of the KEPT cells only) and are
// not: measured on the 10 bench objects they lose the optimum (see README, planning).
enum class SeedScope { all, kept_c, kept_b, kept_c_and_b };

struct PlannerParams {
  double w1 = 1, w2 = 1, w3 = 1;
  int approach_samples = 8;         // around the closing axis (45 degree steps)
  double contact_cone_deg = 30;     // a contact voxel's normal within this of the pad normal
  // [voxels] A voxel within contact_band of the pad's extreme (the footprint's most protruding
  // voxel mean) touches the pad: the patches the seat, the friction check and "both pads touch"
  // are judged on. F1's area counts only those within area_band: a rubber pad presses about
  // 1 mm of the surface and the voxel means of a face lie within about a millimetre of it, so half
  // a voxel is what the area needs, while the seat's mean normal and the friction check keep
  // their whole-voxel patches (the hold limits are set for them). With F1 from the whole voxel a
  // step of less than a voxel is not seen: the YCB potted meat can's top grasp, whose pads press
  // only the lid's rim (2-3 mm proud of the body over its top 8 mm), was a full pad (F1 0) and
  // slipped at the handover (true patches 45 and 27 mm2); with area_band 0.5 its F1 is 0.71 and
  // a grasp across the body wins. Measured and not kept: both at 0.5 (the seat and the friction
  // check on half-voxel patches too): the banana's best grasp, one voxel on a pad, has none there
  // and the next one's fingers met the true fruit on the way down.
  double contact_band = 1.0;
  double area_band = 0.5;
  double max_patch_lean_deg = 12;   // each contact patch's mean normal within this of the closing axis
  // The seat may turn the closing axis at most this far from the seed's line (the seed voxel's
  // normal); the seed and cell bounds allow for exactly this turn (see f2_lower in
  // planner.cpp). At the contact cone (30) it never rejects a seat (the seat is a mean of
  // contact normals, each within the cone). Measured smaller: 12 loses every grasp of the
  // power drill sampled with seed 7 (test_grasp_true_mesh), 6 also with seed 11 (bench_grasp).
  double max_seat_turn_deg = 30;
  double max_approach_up = 0.3;     // approach.z above this means coming from under the object
  // A model captured from one side: a hand coming in from the far side would pass through
  // surfaces nobody saw, so with seen_only only approaches from the seen half-space
  // (horizontal part against seen_dir, the direction the camera looked along) or from above
  // are candidates.
  bool seen_only = false;
  Vec2 seen_dir = Vec2(1, 0);
  double pregrasp_back = 0.10;      // [m] approach path checked from this far back
  // [m] How far the hand keeps off the object's model on its way in beyond what the contacts need
  // (the board's approach_margin; 0: nothing beyond finger_clearance): the jaws stand open this
  // much wider on each side (approach_opening, the opening the mission opens them to before the
  // approach), and against the model's voxels, not the desk, the hand is grown by it all round,
  // the fingers reaching in as far as they did without it (hand_boxes_for_model): it meets every
  // voxel cube the unmargined hand does (the centre-line tests, of whole solid cells, walk its own
  // boxes). The model's surface lies off the true one by a millimetre or more; the pads' contacts
  // are judged on the model as before. The emulator's board: 2 mm (see the README, the mission).
  double approach_margin = 0;
  int top_k = 5;
  double nms_distance = 0.01;       // [m] near-duplicate centres ...
  double nms_angle_deg = 20;        // ... and approach/closing axes within this
  bool exhaustive = false;
  SeedScope scope = SeedScope::all;  // hierarchical search only; exhaustive takes every A voxel
  // Holding against gravity (see holds_against_gravity): pad friction coefficient, grip force
  // per finger (0 = the gripper's max_force) and the friction-ellipse utilisation accepted.
  // The limit is below 1 because voxel contact patches are a one-voxel (5 mm) band of the
  // surface while a rubber pad presses about 1 mm of it: on a curved surface a band of depth d
  // is sqrt(2 R d) wide, so the voxels overestimate the torsional lever by about sqrt(5) = 2.2.
  double friction = 0.5;
  double grip_force = 0;
  double hold_limit = 0.45;
  // Tilting uses the patches' extents, which the voxels see about right but a little wide: 0.9
  // let a power-drill grasp through that tips out on the true mesh (0.78 of its capacity).
  double tilt_limit = 0.75;
  // [N] A horizontal pull at the centre of mass that the grasp must resist besides the weight:
  // the person taking the object at handover tugs at it before the jaws open (the mission sets
  // it; 0 = gravity only, as for planning alone). The hand keeps its orientation relative to
  // the base from grasp to handover and the base then faces the person, so the pull runs along
  // the base's forward axis: pull_dir in the planning frame (the base poses face +x), checked
  // at pull_dir and pull_spread_deg either side of it (base yaw, the person a little off-axis).
  double pull = 0;
  Vec2 pull_dir = Vec2(1, 0);
  double pull_spread_deg = 30;
  // The friction-ellipse utilisation accepted with the pull (hold_limit is for the weight alone,
  // carried the whole way). Measured in the mission on the emulator's desk with its 5 N person:
  // at 0.45 the built-in can loses its only grasps (from above, 37 mm over the centre of mass),
  // which hold the pull on the true mesh at 0.61 of capacity; at 0.7 they stay and the cracker
  // box's top-edge grasp (1.56 of capacity on the true mesh) is still refused.
  double pull_limit = 0.7;
  double manip_ref = 0;             // F3 scale: reference_manipulability(arm); required
  // Optional table bounding the manipulability at a flange pose (built once per arm with
  // manip_ref as its w_ref): the hierarchical search adds the F3 it implies to a candidate's
  // bound. Exhaustive search never prunes with it; given one, it counts the verified
  // candidates whose F3 came out below the bound (PlanStats::bound_broken, a check).
  const ManipBound* manip_bound = nullptr;
  // A check for tests: approaches certified to collide (palm_certain) are built all the same
  // and each of their candidates goes through hand_collides (PlanStats::certificate_broken
  // counts those that do not collide). They still never become grasps.
  bool check_certificates = false;
  // A check for tests (exhaustive): every candidate's F1 + F2 (F3 >= 0) is compared with the
  // bounds the hierarchy would have given its seed, its B cell and its C cell
  // (PlanStats::seed_bound_broken, cell_bound_broken count those below).
  bool check_bounds = false;
  // A measurement for the bench (exhaustive): per A voxel (by index) its seed bound, the
  // smallest F1 + F2 of its candidates that do not collide and the smallest F of those that
  // are reachable (what an exact search must still build seeds for; see SeedCensus).
  std::span<SeedCensus> census{};  // at least one entry per voxel
  IkParams ik;
};

// How far the fingers open beyond the contacts on each side for a hand closing along the unit
// vector x, on a model of voxel edge h: more than a voxel cube reaches along x (half a voxel
// times |x|_1: half a voxel along a grid axis, up to 0.87 of one along a cube diagonal), so the
// contact voxels themselves are no collision, with a tenth of a voxel to spare; at least 0.6
// voxel and 2 mm. With 0.6 voxel for every axis (what a grid axis needs) the contact voxels' own
// cubes reached 0.4 mm into the fingers of a hand closing at 60 degrees to the grid: on the YCB
// banana's and apple's mission models every candidate collided.
double finger_clearance(double h, const Vec3& x);

// The opening the jaws stand at on the way in to a grasp `width` wide closing along x on a model
// of voxel edge h (and at the grasp until they close): finger_clearance plus `margin` beyond the
// contacts on each side, at most the gripper's max_opening (a candidate needs width plus twice
// finger_clearance within it; the margin gives way to the gripper's limit). The planner checks
// the approach with the fingers there and the mission opens them to it before the approach.
double approach_opening(const GripperModel& g, double h, const Vec3& x, double width, double margin);

// The rule seen_only applies (the mission checks planned grasps with the same one).
inline bool approaches_from_unseen_side(const Vec3& approach, const Vec2& seen_dir) {
  return approach.head<2>().dot(seen_dir) < -0.1 && approach.z() > -0.8;
}

struct Grasp {
  Vec3 center, approach, closing;
  double width = 0;
  double F = 0, F1 = 0, F2 = 0, F3 = 0;
  // The largest mass the planner's hold tests would still pass this grasp at (friction
  // ellipse, tilt, the same handover pull), the centre of mass where the model has it; the
  // tilt's capacity as in the direction it tips at the model's mass [kg]. 0: not known (a
  // grasp read from a file).
  double hold_mass = 0;
  Pose2 base;
  JointVector joints{};
};

struct PlanStats {
  int seeds = 0;        // A voxels whose candidates were generated
  int candidates = 0;   // geometric candidates (fit the opening, contact on both pads)
  int verified = 0;     // went through collision and IK
  int weak = 0;         // the pads' friction could not hold the weight (torsion, slip), or no seat
  int heavy = 0;        // of weak: seated, but the hold tests fail at the object's weight (and the pull)
  int collisions = 0;
  int quick_collisions = 0;  // of them, dropped by hand_collides_quick before scoring (not verified)
  int unreachable = 0;
  int cells_visited = 0;
  int certified = 0;     // approaches not built: a voxel inside the palm of all their candidates
  int axis_certified = 0;  // of them, found once the footprint was known: the palm's axis deep in the solid
  int bounded = 0;       // candidates the F3 bound kept from collision and IK (hierarchical)
  int bound_broken = 0;  // exhaustive with a bound: verified candidates with F3 below it
  int certificate_checked = 0, certificate_broken = 0;  // check_certificates only
  int axis_certificate_checked = 0;  // of certificate_checked, candidates of axis-certified sides
  int bounds_checked = 0, seed_bound_broken = 0, cell_bound_broken = 0;  // check_bounds only
  // check_bounds: candidates below F2 on their seed's line with no allowance for the seat turn
  // (the check's own sensitivity: that bound is not valid, and this counts where it fails).
  int line_bound_broken = 0;
  double bound_margin = 0;  // check_bounds: min over candidates of F1 + F2 - the largest of its bounds
  bool cut = false;     // the deadline stopped the search before it proved its answer
};

class GraspPlanner {
 public:
  struct Robot {
    const ArmModel* arm;
    const GripperModel* gripper;
    const BaseModel* base;
  };
  Status start(const VoxelModel& m, const Hierarchy& h, const Robot& robot, const Scene& scene,
               const PlannerParams& p, Arena& arena);
  // Works until done or the budget expires; `done` also when cut by the caller's deadline.
  StepState step(const Budget& budget);
  std::span<const Grasp> grasps() const { return {best_, static_cast<std::size_t>(nbest_)}; }
  const PlanStats& stats() const { return stats_; }
  // Why the list is empty (when it is).
  const char* reason() const;
  void mark_cut() { stats_.cut = true; }

 private:
  struct Candidate {
    Eigen::Vector3f center, closing, approach;
    float width, F1, F2;
    float F3_lb;  // lower bound on F3 (0 without a bound table)
    float hold_mass;  // Grasp::hold_mass [kg]
  };
  struct Entry {
    float key;
    std::int32_t kind;  // 0 C cell, 1 B cell, 2 candidate, 3 A seed
    std::int32_t index;
  };
  // A gathered voxel in the seed's line frame: x along the closing axis, (u, v) across it,
  // nx = the voxel normal along x. Floats: the footprint loop runs over these for every
  // approach, and float halves its memory traffic (the model's positions are floats anyway).
  struct Local {
    float x, u, v;
    float nx, nu, nv;  // the voxel normal in the line's (x, u, v) frame
  };
  // A voxel in a pad's footprint: pad-plane coordinates and which pad (0 = -x, 1 = +x).
  struct Contact {
    float y, z;
    std::int32_t side;
  };
  struct ContactSums;

  // The hand pose a candidate stands for (verify() and the early collision test build the same).
  static HandPose pose_of(const Candidate& c) {
    return {c.center.cast<double>(), c.closing.cast<double>(), c.approach.cast<double>()};
  }
  // Palm centre-line points hand_collides_quick tests in generate(): the palm's front 7.5 mm,
  // where the object is when it collides (measured: about one point tested per collision found).
  static constexpr int kQuickPalmSamples = 4;
  // Palm centre-line points palm_axis_certain tries, from the front back (measured, see there).
  static constexpr int kAxisSamples = 4;
  double seat_slack() const;
  float f2_lower(const Vec3& q, const Vec3& x, double cone, double radius) const;
  float cell_bound(const Cell& c) const;
  bool holds_against_gravity(const Vec3& x, const Vec3& centre, const Vec3& zaxis,
                             std::span<const Contact> contacts, const Vec2& c_minus, const Vec2& c_plus,
                             double& hold_weight) const;
  float seed_bound(const Voxel& v) const;
  double f3_lower(const HandPose& pose) const;
  bool palm_certain(const Vec3& p, const Vec3& x, const Vec3& z, double turn, double max_w) const;
  bool palm_axis_certain(const Vec3& p, const Vec3& x, const Vec3& z, double turn, float xmin, float xmax,
                         double rho) const;
  bool unseen_side(const Vec3& approach) const { return approaches_from_unseen_side(approach, p_.seen_dir); }
  // The voxels one seed's line could touch (see gather()): the core, in every footprint, in
  // core_[0, ncore); the ring, in some footprints, in ring_[ring_first, n) with its (x, u, v)
  // also in ring_x_, ring_u_, ring_v_ for the per-approach test.
  struct Gathered {
    std::size_t ncore = 0, ring_first = 0;
    float core_min = 1e9f, core_max = -1e9f;  // the core's extent along the line
  };
  struct Line {
    Eigen::Vector3f p, x, u, v;  // seed, closing axis and two axes across it
    float x_lo, x_hi;            // the stretch along x a footprint can reach
    float rho_pad, rho_core;     // the cylinder of every footprint, and of the core
    double rho_cell;             // rho_pad plus half a voxel: cells farther hold nothing
  };
  void cull_cells(const Line& line);
  Gathered gather(const Line& line);
  // The ring voxels inside the pad footprint for approach (c, s) into ring_in_, and the
  // footprint's extent along x (core included); returns how many.
  std::size_t ring_footprint(const Gathered& gv, float c, float s, float hl, float hw, float& xmin, float& xmax);
  void generate(std::int32_t a);  // candidates of one A seed -> pushed (or verified if exhaustive)
  bool hand_collides_on_way_in(const Candidate& c) const;  // the approach from pregrasp_back in
  void verify(const Candidate& c);
  double threshold() const;
  void push(Entry e);
  Entry pop();

  static constexpr int kMaxK = 16;
  const VoxelModel* m_ = nullptr;
  const Hierarchy* h_ = nullptr;
  Robot robot_{};
  Scene scene_;
  PlannerParams p_;
  double cos_cone_ = 0, cos_seat_ = 0, cos_turn_ = 0, turn_angle_ = 0, L_ = 0;
  static constexpr int kMaxApproach = 64;
  double approach_cos_[kMaxApproach] = {}, approach_sin_[kMaxApproach] = {};
  std::span<Candidate> cands_;
  std::size_t ncand_ = 0;
  std::span<Entry> heap_;
  std::size_t nheap_ = 0;
  std::span<Local> core_, ring_;
  std::span<float> ring_x_, ring_u_, ring_v_;  // the ring's (x, u, v) again, contiguous for ring_footprint
  std::span<std::int32_t> ring_mask_;  // per ring voxel: inside the current footprint (0 / 1)
  std::span<Contact> footprint_;
  std::span<std::int32_t> ring_in_;  // the ring voxels inside the current footprint
  // The A voxels' positions and normals in Hierarchy::order (the order gather() visits them
  // in), one array per coordinate: the cylinder test runs over them four at a time.
  std::span<float> a_px_, a_py_, a_pz_, a_nx_, a_ny_, a_nz_;
  SolidCount solid_;  // the model's solid cells over boxes, for palm_axis_certain
  std::span<std::int32_t> c_hit_;  // cull_cells(): per C cell, whether its sphere meets the line's cylinder
  std::span<std::int32_t> c_hits_;  // gather(): the indices of those that do
  std::span<std::int32_t> b_of_, c_of_;  // check_bounds: each A voxel's B and C cell
  std::size_t cursor_ = 0;  // exhaustive: next A voxel
  std::int32_t seed_ = -1;  // the A voxel generate() is at (for the census)
  bool overflow_ = false;
  Grasp best_[kMaxK];
  int nbest_ = 0;
  PlanStats stats_;
};

}  // namespace magpie::grasp
