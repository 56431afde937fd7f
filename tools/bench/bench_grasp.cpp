// Grasp planning benchmark, the paper's Fig. 4 columns (voxels A/B/C, candidates, time with the
// hierarchy, time exhaustive, ratio) plus the optimality gap, the planning arena's high-water
// and the emulator's verdict on the top grasp against the TRUE mesh; then the targets
// with met / MISSED. Times are this thread's CPU time (one core), medians over --runs runs,
// model building (voxels, fill, hierarchy) included, PLY/OBJ loading and sampling excluded.
//
//   bench_grasp [--runs N] [--only NAME] [--mode both|hier|exh] [--no-judge] [--no-bound] [--seat-turn DEG]
//               [--margin M] [--scope all|kept-c|kept-b|kept-cb] [--hier ANGLE,MIN_B,MIN_C] [--grasps] [--census]
// --only and --mode exist for profiling one object under callgrind or perf; --grasps prints
// every grasp each search returned (F, centre, approach, closing: to compare two builds);
// --census runs exhaustive search once more recording every seed (PlannerParams::census): how
// many seeds an exact search must build whatever it knows of collisions, and how alone the
// optimum is (the next seed's best F, the seeds with a grasp within 1 cm of the optimum's).
// --scope restricts the hierarchical search's seeds to the A voxels of kept C cells, kept B cells
// or both (PlannerParams::scope, the paper's scope; inexact) and --hier sets the hierarchy's
// thresholds (HierarchyParams: similar-normal angle, A voxels of 8 per B cell, B cells of 8 per C).
//
// --margin M sets PlannerParams::approach_margin [m] (the board's 2 mm by default). Measured
// 2026-12-22 14:45, three runs each interleaved, margin 0 against 2 mm, medians: hier total cracker
// box 16.9 / 16.9 ms (worst, the 20 ms met), soup 7.8 / 7.8, mustard 7.2 / 7.5, meat 9.7 / 5.6,
// banana 3.8 / 3.6, apple 3.6 / 3.4, drill 10.4 / 10.4, built-in box 7.2 / 7.3, can 6.4 / 6.3,
// bottle 8.1 / 8.1; best F the same but mustard 0.9857 -> 1.1291 and meat 1.4271 -> 0.7179 (holds
// on the true mesh); gap 0.00 % on all 11, 7/7 YCB top grasps hold on the true mesh, arena 4.7 MiB;
// cracker box GraspPlanner::step 206.46M / 206.47M instructions (callgrind).
//
// Measured 2026-12-22 09:45 with F1's area counted within half a voxel of the pads' extreme
// (PlannerParams::area_band; the contact band stays a voxel): thread CPU, three runs interleaved
// with the build before (in brackets; the machine loaded by two missions), medians: hier total
// cracker box 19.3 (20.1), soup 8.9 (11.4), mustard 8.2 (7.9), meat 10.7 (6.8), banana 4.3 (4.0),
// apple 4.1 (4.2), drill 11.8 (11.7), built-in box 7.7 (8.2), can 7.3 (9.5), bottle 9.4 (8.1) ms,
// the 20 ms target met in all three (worst 19.3-19.4). Best F: cracker box 0.7031 -> 0.7828, soup
// 0.4829 -> 0.6076, mustard 0.5683 -> 0.9857, meat 0.6826 -> 1.4271, banana 0.7226 -> 0.9726, apple
// 0.5094 -> 0.7041, drill 1.4294 -> 1.5127, built-in box 0.3532 (same), can 0.4757 -> 0.6092,
// bottle 0.7255 -> 1.0492; gap 0.00 % on all 11, 7/7 YCB top grasps hold on the true mesh.
// Rebased on the weighing (6d60002), loaded by a build and two missions, three runs interleaved with
// main's build: cracker box 20.8 (20.8) ms, worst 19.3 / 20.8 / 21.4 (main 20.2 / 20.8 / 22.1):
// the 20 ms target missed by both under that load; meat 10.8 (6.6), soup 9.4 (11.4), the rest
// within 0.6 ms; gap 0.00 %, 7/7 hold.
// Rebased on the gather speedup (d6a7419), one run loaded by the test suite: hier total 3.6-17.5 ms
// (cracker box 17.5, meat 10.1), every best F as before it, gap 0.00 %, 7/7 hold.
// Measured 2026-12-22 09:20 with the fingers opened beyond the contacts by a voxel cube's reach
// along the closing axis (finger_clearance; was 0.6 voxel on every axis): thread CPU, three runs
// interleaved with main's build (in brackets), medians: hier total cracker box 19.7 (20.4), soup
// 10.9 (8.6), mustard 7.5 (8.6), meat 6.3 (6.4), banana 3.8 (3.7), apple 4.1 (4.1), drill 11.3
// (11.6), built-in box 8.0 (8.0), can 9.1 (7.0), bottle 7.9 (8.3) ms: the 20 ms target met in all
// three runs (main 20.1-20.4: missed in all three). Best F changed where hands close off the grid:
// mustard 1.3786 -> 0.5683, apple 0.5247 -> 0.5094, built-in bottle 0.8890 -> 0.7255, the other
// eight the same; gap 0.00 % on all 11, 7/7 YCB top grasps hold on the true mesh, arena 4.6 MiB.
// Measured 2026-12-22 06:30, looking for the ratio of 7 with the best F within 1 % (issue 5): none
// found. --census: on nine of the ten objects the optimum is one seed's alone, the next seed's
// best grasp 3.1-16.4 % worse (built-in box 0.46 %), 0-10 seeds with a grasp within 1 cm of it
// (mustard 0, drill 1): an inexact search within 1 % must still build that seed. Search ratios
// (exh / hier, search alone, medians of 3, loaded machine) and gaps, 10 objects:
//   --scope kept-c (30 deg, 4, 3, the board's): 1.4-4.0, built-in box 7.6; cracker box +9.3 %,
//     banana +53 %, built-in bottle +18.5 %, drill no grasp.
//   --scope kept-b: every optimum kept, 61-77 % of the seeds built, 1.2-4.0 (built-in box 7.6).
//   --scope kept-cb: 1.8-5.3 (box 10.8), the same four lost; with --hier 60,4,2 every optimum
//     kept, 61-79 % of the seeds, 1.3-3.3 (box 7.0). --hier 30,5,3 kept-b: 2.3-9.9, six lost
//     (the built-in box keeps no B cell: a face's B cell holds at most 4 A voxels).
//   Kept-cell masks over angle 20-60 deg, 1-8 A voxels, 1-8 B cells, evaluated on the census's
//   per-seed best F: every setting that keeps all ten optima builds at least 75 % of the seeds on
//   its worst object; every one that builds under a seventh on every object loses all ten.
//   A collision screen per seed before the gather, at the line's midpoint (the far side from the
//   walk) with no seat turn, over every approach: desk and the palm's first 4 axis samples skip
//   25-82 % of the seeds, 1.2-4.9, soup can +16.4 %; hand_collides skips 58-100 % and loses all
//   ten (+12-93 %, mustard, apple and drill no grasp); with the seat from the seed's and the far
//   voxel's normals and the fingers 5 or 10 mm wider still five lost (apple and drill no grasp):
//   the grasps that win clear the object by millimetres once seated. The palm certificate
//   before the gather assuming a 3, 5 or 9 degree turn: every optimum kept, 0-1593 seeds skipped
//   (none on the cans, banana and apple), 0.9-4.9.
//   Ordering seeds by the palm's depth into the object at the line's midpoint (the palm's 110 x 30
//   mm window, best approach): 4-61 % of the seeds come before the optimum's. Coarse to fine (one
//   seed in three by grid parity, then every seed within 2 cm of the best three, repeated;
//   estimated from the census): every optimum found with 34-45 % of the seeds built.
//
// Measured 2026-12-22 04:40 with the contacts' pad-plane coordinates only for sides past the early
// collision test, the core's contact sums kept between approaches of one footprint extent, no
// working array zeroed, pass 1's cell per point kept for pass 2 of the voxel model and a cheaper
// exact floor: cracker box planning instructions (callgrind, hierarchical, model included) 259.2M
// -> 239.1M (-7.7 %), every grasp of both searches bit-identical on all 11 objects and every count
// the same; thread CPU, two runs of --runs 3 interleaved with the previous build (in brackets),
// load 3-5: hier total cracker box 20.2, 19.6 (20.3, 20.5) ms, the others 3.6-11.5 (3.9-12.1),
// median 8.0 (8.3): the 20 ms target met in one run of two, no margin. Instructions fell more
// than time: the loops that lost work are the vectorised ones; what is left is memory-bound
// (grid and summed-area lookups in the certificates, the gather) or divisions (cell lookups).
// Tried and not kept: cell lookups by a multiplication with the division only near a cell edge
// (exact, +10.5M instructions, slower), a byte-per-cell solid grid for solid() (no faster), the
// palm certificate before the gather with the seat's turn bounded by the normal cones of the C
// cells the cylinder meets (330 cracker box sides, no seed skipped, 241.4M -> 254.5M) or of the B
// cells (1292 sides, 293.4M). --census on the same objects: seeds with a bound below the optimum
// 98.9-100 %, with any candidate clear of collision 2-173 per object, with one whose F1 + F2 is
// below the optimum 2-120: exhaustive builds 19-1316 times more seeds than a search that knew
// collisions before building them would; knowing scores alone, the hierarchy builds nearly all.
// Measured 2026-12-15 08:30 with the palm-axis certificate (a side whose palm centre line is
// certainly in the solid model once its footprint is known is not built; SolidCount): cracker box
// 3059 sides certified, quick collisions 7692 -> 4656, candidates 11899 -> 8841; planning
// instructions (callgrind, hierarchical, model included) 268.2M -> 259.2M (-3.4 %); every grasp of
// both searches the same on all 11 objects (printed to 4-6 decimals; --grasps now also prints every
// number as a hex float); thread CPU on a machine that ran every time about twice as slow as at
// 05:50, medians of 3 interleaved invocations of --runs 3: hier total 50.0 (main) against 49.3 ms,
// within the noise; the cracker box still MISSES 20 ms. Round objects certify 0-1 sides (the seat's
// turn leaves too much slack), the built-in box 247, mustard 75, potted meat 52. A chessboard depth
// map instead of the summed-area table certified fewer (2717) and cost 7.8M instructions to build
// (not vectorised at -O2): 266.0M in all.
// Measured 2026-12-15 05:50 with the gather and the footprints branch-free and vectorised and the C
// spheres culled in floats in hand_collides (shared 2-core machine, load 5-6 with other jobs
// compiling, thread CPU, medians of 3 invocations of --runs 3, each interleaved with main's build
// of 0fe70a6 in the same minutes; main in brackets): hier total cracker box 24.6 (38.9), soup 9.5
// (14.5), mustard 9.9 (15.5), meat 7.2 (10.8), banana 4.3 (6.9), apple 4.8 (7.6), drill 12.8
// (22.9), built-in box 9.2 (14.3), can 7.8 (12.1), bottle 9.5 (15.1) ms, median 9.4 (14.4): the
// drill now meets 20 ms, the cracker box still MISSES it; exhaustive total drops the same way
// (cracker box 43.3 -> 27.7, drill 22.6 -> 11.7); every grasp of both searches bit-identical on all
// 11 objects (F, F1-F3, centre, axes, width, base pose and joints printed as hex floats) and every
// count the same, gap 0.00 %, 7/7 hold, arena 4.4 MiB. Instructions barely moved (callgrind,
// cracker box planning: 265M -> 268M); mispredicted branches 1.82M -> 0.66M (the core/ring and
// contact-side tests followed the surface, not a pattern), and the contact sums no longer build a
// Vec2 per voxel through memory (a store-forwarding stall per voxel). Measured and not kept: a
// B-sphere cull inside the gather (vectorised like the C cull: 40 % fewer voxel tests, more
// mispredicted branches, no faster) and packed B spheres in hand_collides (no faster). Not tried,
// from the profile: SAT instead of GJK (libccd is under 0.5 % of the cracker box's planning: the
// centre and face-axis tests settle nearly every voxel), IK seeds cached between neighbouring
// candidates (F3 would depend on the order candidates are verified in; best_reach gets no warm
// start for that reason). Left on the cracker box (perf): generate's own loops 27 % (the walk along
// the line to the far side 6 %, contacts 8 %), the gather 23 %, hand_collides 9 %, the voxel model
// 6 %, ring footprints 5 %, palm certificates 5 %, the C cull 4 %.
// Measured 2026-12-15 02:40 with the early collision test (hand_collides_quick before the friction
// check, F3 and the heap), the packed gather and the shared ring sweep (shared 2-core machine, load
// 5, thread CPU, medians of 3; main just before in brackets, same run conditions): hier total
// cracker box 36.1 (42.5), soup 13.4 (21.2), mustard 17.6 (18.1), meat 12.0 (12.1), banana 6.5
// (7.9), apple 8.2 (9.3), drill 24.7 (26.4), built-in box 13.3 (13.9), can 11.8 (14.3), bottle 14.7
// (19.7) ms, median 13.3 (16.2): MISSED on the cracker box and the drill; exh / hier 0.95-3.5
// (MISSED); every grasp of both searches the same on all 11 objects (--grasps), gap 0.00 %, 7/7
// hold, arena 4.3 MiB. Instructions (callgrind, hierarchical search): cracker box 276M -> 246M,
// drill 139M -> 133M. Of the candidates that reach the collision test 84-94 % collide at the desk
// or the palm's front (cracker box, drill, built-in bottle), found there with about one lookup.
// What is left on the drill is the gather and the footprints (97 % of its search in generate, the
// A-voxel loop about 38 %), spread over plain float arithmetic.
// Measured 2026-12-14 20:00 with the arm-vs-desk test (d1294d7, otherwise idle machine, medians of
// 3): hier total 8.0-42.0 ms (median 15.6; MISSED: cracker box 42.0, drill 26.5), exh / hier
// 0.9-3.6, gap 0.00 %, arena 4.1 MiB, 7/7 hold.
// Measured 2026-12-14 16:00 with the valid seed/cell bounds (0669968; shared 2-core machine,
// thread CPU ms, medians of 3 hier / 2 exh runs): hier total 8.7-56.6 ms (median over objects
// 18.6; target MISSED: cracker box 56.6, drill 27.5, bottle 24.9, mustard 20.4), exh / hier
// 0.88-3.4 total (median 0.94; target >= 7 MISSED, the built-in box 3.4, potted meat 1.8, the
// rest 0.9-1.1), gap 0.00% (met), arena <= 4.1 MiB (met; 5.3 for the wide box), 7/7 YCB top
// grasps hold on the true mesh (met), wide box: no grasp (met). Times move by 10-20 % with the
// machine's load: compare instruction counts (callgrind, hierarchical search: cracker box 274M,
// built-in box 95M).
// Why the ratio stays near 1: 95-99% of candidates collide, and no bound on F sees that. With
// F3 known exactly for every candidate (an oracle, measured on the cracker box), 1464 of the
// 1628 seeds whose F1 + F2 is below the optimum (0.703: an edge grasp, F2 0.61, F3 0.09) would
// still have to be built, so a better F3 bound cannot give 7x; what can is knowing, per cell,
// that every approach of every seed in it collides before building any of them. The palm
// certificate cannot say that on curved objects: it needs the seat's turn bound (the largest
// angle from the seed's line to a contact-cone normal in reach of the pads) below about 0.15
// (chord), and gives up at 0.5; seeds that fit the opening have it at 0.5 or more on the soup
// can 79 %, built-in can 81 %, apple 82 %, drill 76 %, mustard 56 % (below 0.15: under 1 %), the
// cracker box 14 % (below 0.15: 15 %). A bound for a whole B cell (one gathering of every voxel
// its seeds could reach) is looser still (largest angle 8-12 deg on flat faces, 26-32 near an
// edge): on the cracker box it skipped 258 of 5022 seeds and cost more than it saved (274M ->
// 324M instructions). A certificate on curved objects needs a tighter seat bound than the
// largest normal (the seat is their mean) or a witness that does not depend on the turn.
// The paper's own shortcut, seeds only inside KEPT C and B cells: see --scope (2026-12-22 above);
// it loses the optimum, so the search keeps every cell. A floor on a seed once gathered (F1 from the voxels
// facing each pad, F2 at the turn they allow) dropped only 0-153 seeds per object (cracker box
// 64 of 5022): F1 is near 0 on every face and the optimum is set by collisions, not scores.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "algo/grasp/plan_job.hpp"
#include "algo/grasp/sample_shapes.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mesh.hpp"
#include "boards/emulator/board_desc.hpp"
#include "boards/emulator/grasp_physics.hpp"

using namespace magpie;

namespace {

std::uint64_t cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Run {
  double ms = 0;       // median total
  double model_ms = 0; // median of the model-building part (voxels, fill, hierarchy)
  std::size_t high_water = 0;
  std::unique_ptr<grasp::PlanJob> job;
  std::vector<unsigned char> mem;
  bool ok = false;
};

// What every run of one invocation shares besides the search: the hierarchy's thresholds and the
// hierarchical search's seed scope (--scope, --hier).
struct Setup {
  grasp::HierarchyParams hierarchy;
  grasp::SeedScope scope = grasp::SeedScope::all;
  double approach_margin = emu::kEmulatorBoard.approach_margin;  // --margin M [m]; the firmware's by default
};

void plan(Run& r, const std::vector<pc::OrientedPoint>& pts, double mass, bool exhaustive, double manip_ref,
          const grasp::ManipBound* bound, int runs, double seat_turn_deg, const Setup& setup,
          std::span<grasp::SeedCensus> census = {}) {
  const auto& bd = emu::kEmulatorBoard;
  r.mem.assign(bd.memory.arenas[3].bytes, 0);  // "planning"
  std::vector<double> total, model;
  for (int k = 0; k < runs; ++k) {
    Arena arena("planning", r.mem.data(), r.mem.size());
    grasp::PlanRequest req;
    req.voxel.voxel = bd.voxel_size;
    req.voxel.table_z = 0.4;
    req.voxel.mass = mass;
    req.planner.exhaustive = exhaustive;
    req.planner.manip_ref = manip_ref;
    req.planner.manip_bound = bound;
    req.planner.max_seat_turn_deg = seat_turn_deg;
    req.planner.census = census;
    req.planner.scope = setup.scope;
    req.planner.approach_margin = setup.approach_margin;
    req.hierarchy = setup.hierarchy;
    r.job = std::make_unique<grasp::PlanJob>();
    const std::uint64_t t0 = cpu_us();
    Status s = r.job->start(pts, req, {&bd.arm, &bd.gripper, &bd.base}, arena);
    if (!s) {
      std::printf("  error: %s\n", s.message());
      return;
    }
    const std::uint64_t t1 = cpu_us();
    while (r.job->step(Budget::unlimited()) == StepState::running) {
    }
    total.push_back((cpu_us() - t0) / 1000.0);
    model.push_back((t1 - t0) / 1000.0);
    r.high_water = std::max(r.high_water, arena.high_water());
  }
  r.ms = median(total);
  r.model_ms = median(model);
  r.ok = true;
}

struct Object {
  std::string name;
  mesh::Mesh mesh;
  double mass;
  bool ycb;
};

std::string verdict_of(const Object& o, const grasp::SampleParams& sp, std::span<const grasp::Grasp> gs) {
  if (gs.empty()) return "no grasp";
  Eigen::Vector3f lo = o.mesh.vertices[0], hi = o.mesh.vertices[0];
  for (const auto& v : o.mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  Pose3 obj = Pose3::Identity();
  obj.translation() = sp.at - Vec3(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
  emu::HandPose hp{gs[0].center, gs[0].approach, gs[0].closing};
  const emu::GraspVerdict v = emu::judge_grasp(o.mesh, obj, hp, emu::kEmulatorBoard.gripper, o.mass);
  return std::string(v.holds ? "holds" : "FAILS") + " (" + emu::grasp_reason_name(v.reason) + ")";
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::string only, mode = "both";
  bool judge = true, use_bound = true, print_grasps = false, census = false;
  double seat_turn = grasp::PlannerParams{}.max_seat_turn_deg;
  Setup setup;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) only = argv[++i];
    else if (!std::strcmp(argv[i], "--mode") && i + 1 < argc) mode = argv[++i];
    else if (!std::strcmp(argv[i], "--no-judge")) judge = false;
    else if (!std::strcmp(argv[i], "--no-bound")) use_bound = false;
    else if (!std::strcmp(argv[i], "--grasps")) print_grasps = true;
    else if (!std::strcmp(argv[i], "--census")) census = true;
    else if (!std::strcmp(argv[i], "--seat-turn") && i + 1 < argc) seat_turn = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--margin") && i + 1 < argc) setup.approach_margin = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--scope") && i + 1 < argc) {
      const std::string v = argv[++i];
      if (v == "all") setup.scope = grasp::SeedScope::all;
      else if (v == "kept-c") setup.scope = grasp::SeedScope::kept_c;
      else if (v == "kept-b") setup.scope = grasp::SeedScope::kept_b;
      else if (v == "kept-cb") setup.scope = grasp::SeedScope::kept_c_and_b;
      else {
        std::fprintf(stderr, "--scope: all, kept-c, kept-b or kept-cb\n");
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--hier") && i + 1 < argc) {
      // ANGLE,MIN_B,MIN_C (HierarchyParams)
      if (std::sscanf(argv[++i], "%lf,%d,%d", &setup.hierarchy.angle_deg, &setup.hierarchy.min_similar_b,
                      &setup.hierarchy.min_similar_c) != 3) {
        std::fprintf(stderr, "--hier ANGLE,MIN_B,MIN_C\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "usage: bench_grasp [--runs N] [--only NAME] [--mode both|hier|exh] [--no-judge] [--no-bound] [--seat-turn DEG] [--margin M] [--scope all|kept-c|kept-b|kept-cb] [--hier ANGLE,MIN_B,MIN_C] [--grasps] [--census]\n");
      return 2;
    }
  }
  const auto& bd = emu::kEmulatorBoard;
  const double manip_ref = grasp::reference_manipulability(bd.arm);
  // The F3 bound table is a per-arm constant like manip_ref: built once, not timed per object.
  const grasp::ManipBoundParams mbp;
  std::vector<std::uint8_t> bound_mem(grasp::ManipBound::bytes(mbp));
  grasp::ManipBound bound;
  {
    const std::uint64_t t0 = cpu_us();
    const Status s = bound.build(bd.arm, mbp, manip_ref, bound_mem);
    if (!s) {
      std::fprintf(stderr, "manipulability bound: %s\n", s.message());
      return 1;
    }
    std::printf("F3 bound table: %zu KiB, built in %.0f ms (once per arm)%s\n\n", bound_mem.size() / 1024,
                (cpu_us() - t0) / 1000.0, use_bound ? "" : "; not used (--no-bound)");
  }
  std::vector<Object> objects;
  const char* ycb[][2] = {{"003_cracker_box", "0.411"}, {"005_tomato_soup_can", "0.349"},
                          {"006_mustard_bottle", "0.603"}, {"010_potted_meat_can", "0.370"},
                          {"011_banana", "0.066"},      {"013_apple", "0.068"},
                          {"035_power_drill", "0.895"}};
  auto wanted = [&](const std::string& name) { return only.empty() || name.find(only) != std::string::npos; };
  for (const auto& y : ycb) {
    if (!wanted(y[0])) continue;
    const std::string path = std::string(MAGPIE_SOURCE_DIR) + "/../shared/data/ycb/" + y[0] + "/textured.obj";
    auto m = mesh::load_obj(path);
    if (!m) {
      std::printf("SKIPPED %s: %s\n", y[0], m.error().text);
      continue;
    }
    objects.push_back({y[0], std::move(*m), std::atof(y[1]), true});
  }
  for (const char* b : {"box", "can", "bottle"}) {
    if (!wanted(std::string("builtin:") + b)) continue;
    auto m = mesh::make_builtin(b, 1);
    if (m) objects.push_back({std::string("builtin:") + b, std::move(*m), 0.3, false});
  }
  if (wanted("builtin:wide_box_200mm"))
    objects.push_back({"builtin:wide_box_200mm", mesh::make_box(Eigen::Vector3f(0.2f, 0.2f, 0.1f), 1, false), 1.0, false});

  const bool do_h = mode != "exh", do_e = mode != "hier";
  std::printf("| object | A | B | C | candidates | seeds hier / exh | verified hier / exh | hier: weak/coll(quick)/unreach/F3-bounded/certified(axis) | exh: weak/coll(quick)/unreach/certified(axis) | model ms | hier search ms | exh search ms | search ratio | hier total ms | exh total ms | total ratio | F hier | F exh | gap %% | arena KiB | top grasp on true mesh |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  double worst_h = 0, worst_ratio = 1e30, worst_gap = 0, worst_search_ratio = 1e30;
  std::vector<double> all_h, all_ratio, all_search_ratio;
  std::size_t worst_arena = 0;
  int ycb_total = 0, ycb_hold = 0;
  bool wide_ok = true;
  for (const Object& o : objects) {
    grasp::SampleParams sp;
    sp.at = Vec3(0.8, 0.0, 0.4);
    sp.seed = 11;
    const auto pts = grasp::sample_mesh(o.mesh, sp);
    Run h, e;
    // Only the hierarchy prunes with the F3 bound; exhaustive runs without it (it would only
    // check it there).
    if (do_h) plan(h, pts, o.mass, false, manip_ref, use_bound ? &bound : nullptr, runs, seat_turn, setup);
    if (do_e) plan(e, pts, o.mass, true, manip_ref, nullptr, std::max(1, runs / 2 + 1), seat_turn, setup);
    const Run& any = do_h ? h : e;
    if (!any.ok) continue;
    const auto gh = do_h ? h.job->planner().grasps() : std::span<const grasp::Grasp>{};
    const auto ge = do_e ? e.job->planner().grasps() : std::span<const grasp::Grasp>{};
    const double fh = gh.empty() ? 0 : gh[0].F, fe = ge.empty() ? 0 : ge[0].F;
    const std::string verdict = judge && do_h ? verdict_of(o, sp, gh) : "-";
    const double ratio = h.ms > 0 && do_e ? e.ms / h.ms : 0.0;
    const double h_search = h.ms - h.model_ms, e_search = e.ms - e.model_ms;
    const double search_ratio = h_search > 0 && do_e ? e_search / h_search : 0.0;
    const double gap = fe > 0 && do_h ? 100.0 * (fh - fe) / fe : 0.0;
    const auto& mdl = any.job->model();
    const auto& hi = any.job->hierarchy();
    grasp::PlanStats sh = do_h ? h.job->planner().stats() : grasp::PlanStats{};
    grasp::PlanStats se = do_e ? e.job->planner().stats() : grasp::PlanStats{};
    // Candidates: every candidate of every A voxel, as exhaustive search generates them.
    const int candidates = do_e ? se.candidates : sh.candidates;
    std::printf("| %s | %zu | %d | %d | %d | %d / %d | %d / %d | %d/%d(%d)/%d/%d/%d(%d) | %d/%d(%d)/%d/%d(%d) | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.4f | %.4f | %.2f | %zu | %s |\n",
                o.name.c_str(), mdl.voxels.size(), hi.kept_b, hi.kept_c, candidates, sh.seeds, se.seeds, sh.verified,
                se.verified, sh.weak, sh.collisions, sh.quick_collisions, sh.unreachable, sh.bounded, sh.certified,
                sh.axis_certified, se.weak, se.collisions, se.quick_collisions, se.unreachable, se.certified, se.axis_certified,
                any.model_ms, h_search, e_search, search_ratio, h.ms, e.ms, ratio, fh, fe, gap,
                std::max(h.high_water, e.high_water) / 1024, verdict.c_str());
    if (print_grasps) {
      auto dump = [&](const char* search, std::span<const grasp::Grasp> gs) {
        for (std::size_t r = 0; r < gs.size(); ++r) {
          const grasp::Grasp& g = gs[r];
          std::printf("  %s %s #%zu F %.6f centre %.5f %.5f %.5f approach %.4f %.4f %.4f closing %.4f %.4f %.4f\n",
                      o.name.c_str(), search, r + 1, g.F, g.center.x(), g.center.y(), g.center.z(), g.approach.x(),
                      g.approach.y(), g.approach.z(), g.closing.x(), g.closing.y(), g.closing.z());
          // Every number again exactly (hex floats), to compare two builds bit for bit.
          std::printf("  %s %s #%zu exact", o.name.c_str(), search, r + 1);
          for (double v : {g.F, g.F1, g.F2, g.F3, g.width, g.center.x(), g.center.y(), g.center.z(), g.approach.x(),
                           g.approach.y(), g.approach.z(), g.closing.x(), g.closing.y(), g.closing.z(), g.base.x,
                           g.base.y, g.base.yaw})
            std::printf(" %a", v);
          for (double q : g.joints) std::printf(" %a", q);
          std::printf("\n");
        }
      };
      dump("hier", gh);
      dump("exh", ge);
    }
    if (census && do_h && !ge.empty()) {
      // What an exact search must still build (one more exhaustive run recording every seed).
      std::vector<grasp::SeedCensus> cs(mdl.voxels.size());
      Run c;
      plan(c, pts, o.mass, true, manip_ref, nullptr, 1, seat_turn, setup, cs);
      int below = 0, free_any = 0, free_of_below = 0, free_f12_below = 0, within = 0, reachable = 0;
      std::size_t opt_seed = 0;
      for (std::size_t i = 0; i < cs.size(); ++i) {
        const grasp::SeedCensus& k = cs[i];
        below += k.bound < fe;
        free_any += k.free_f12 < 1e30f;
        free_of_below += k.bound < fe && k.free_f12 < 1e30f;
        free_f12_below += k.free_f12 < fe;
        within += k.best_f <= fe * 1.01;
        reachable += k.best_f < 1e30f;
        if (k.best_f < cs[opt_seed].best_f) opt_seed = i;
      }
      // How alone the optimum is: the best grasp of any other seed, and the seeds with a grasp
      // near the optimum's seed (an inexact search must build that seed or one of these).
      float second = std::numeric_limits<float>::infinity();
      int near_opt = 0;
      for (std::size_t i = 0; i < cs.size(); ++i) {
        if (i == opt_seed || !(cs[i].best_f < 1e30f)) continue;
        second = std::min(second, cs[i].best_f);
        near_opt += (mdl.voxels[i].p - mdl.voxels[opt_seed].p).norm() <= 0.01f;
      }
      std::printf("  census %s: seeds %zu, generated hier %d / exh %d; seed bound below the optimum %d; with a candidate "
                  "clear of collision %d (of those below the bound %d), of which F1 + F2 below the optimum %d; "
                  "with a grasp within 1 %% of the optimum %d; seeds exh / (clear, F1 + F2 below) %.1f; with a grasp %d, "
                  "the next seed's best F %+.2f %% over the optimum, seeds with a grasp within 1 cm of the optimum's %d\n",
                  o.name.c_str(), cs.size(), sh.seeds, se.seeds, below, free_any, free_of_below, free_f12_below, within,
                  free_f12_below > 0 ? double(se.seeds) / free_f12_below : 0.0, reachable,
                  std::isfinite(second) ? 100.0 * (second - cs[opt_seed].best_f) / cs[opt_seed].best_f : 0.0, near_opt);
    }
    std::fflush(stdout);
    const bool wide = o.name == "builtin:wide_box_200mm";
    if (wide) {
      wide_ok = gh.empty() && ge.empty();
      continue;  // nothing to search: its time and ratio say nothing about the hierarchy
    }
    worst_h = std::max(worst_h, h.ms);
    all_h.push_back(h.ms);
    if (do_e && do_h) {
      worst_ratio = std::min(worst_ratio, ratio);
      worst_search_ratio = std::min(worst_search_ratio, search_ratio);
      all_ratio.push_back(ratio);
      all_search_ratio.push_back(search_ratio);
    }
    worst_gap = std::max(worst_gap, gap);
    worst_arena = std::max({worst_arena, h.high_water, e.high_water});
    if (o.ycb) {
      ++ycb_total;
      ycb_hold += verdict.rfind("holds", 0) == 0;
    }
  }
  std::printf("\nthread CPU ms, medians of %d (hier) / %d (exh) runs. 'model ms' = voxels, fill, mass and hierarchy\n"
              "(shared by both searches); 'search ms' = the grasp search alone; 'total ms' = model + search (what the\n"
              "targets judge). 'seeds' = A voxels whose candidates were generated; 'verified' = candidates that reached\n"
              "collision + IK; 'quick' = of the collisions, those found by the desk and palm-front test before scoring\n"
              "(not verified); 'F3-bounded' = kept from them by the F3 bound; 'certified' = approach sides not built at\n"
              "all because a voxel lies inside the palm of every candidate they could give, or (axis) once their\n"
              "footprint is known, the palm's centre line lies deep in the solid model for all of them (both\n"
              "searches; so 'candidates' counts only the approaches built). Medians over objects: hier total %.1f ms, total ratio\n"
              "%.2f, search ratio %.2f\n",
              runs, std::max(1, runs / 2 + 1), median(all_h), median(all_ratio), median(all_search_ratio));
  auto met = [](bool b) { return b ? "met" : "MISSED"; };
  std::printf("targets (the wide box excluded from time and ratio):\n");
  if (do_h) std::printf("  hierarchical <= 20 ms per object (total, model included): worst %.1f ms  %s\n", worst_h, met(worst_h <= 20));
  if (do_h && do_e) {
    std::printf("  exhaustive / hierarchical >= 7 (total): worst %.2f  %s\n", worst_ratio, met(worst_ratio >= 7));
    std::printf("  exhaustive / hierarchical >= 7 (search alone): worst %.2f  %s\n", worst_search_ratio,
                met(worst_search_ratio >= 7));
    std::printf("  hierarchical best F within 1%% of exhaustive: worst %.2f%%  %s\n", worst_gap, met(worst_gap <= 1));
  }
  std::printf("  planning arena <= 16 MiB: worst %.1f MiB  %s\n", worst_arena / 1048576.0,
              met(worst_arena <= (16u << 20)));
  if (judge && do_h)
    std::printf("  top grasp holds on the true mesh: %d / %d YCB objects  %s\n", ycb_hold, ycb_total,
                met(ycb_hold == ycb_total));
  std::printf("  untouchably wide box gets no grasp: %s\n", met(wide_ok));
  return 0;
}
