// Contact physics of the parallel-jaw gripper against an object's TRUE mesh: where each pad
// stops when closing, whether the hand collides, and whether the closed grasp holds the object
// against gravity (Coulomb friction, ellipsoidal limit surface for force + torsion).
//
// Hand frame (shared with the grasp planner): origin = midpoint between the pad centres;
// x = closing axis; z = approach (palm -> fingertips); y = z x x. The pads are the planes
// x = -/+ width/2 spanning z in [-pad_length/2, +pad_length/2] and y in [-pad_width/2,
// +pad_width/2]. Each finger is a box finger_thickness thick outside its pad, running back
// finger_length from the tip (z = pad_length/2); the palm box (palm[0] x palm[1] x palm[2],
// centred on x = y = 0) has its front face at z = pad_length/2 - finger_length.
//
// Contact model, in short: a pad stops at the first mesh point it meets inside its sweep; the
// patch is the mesh surface within kPadCompliance of the stopped pad face (rubber pads sink
// about a millimetre under 40 N), projected onto the pad; pressure is uniform over it. Both
// patches must exist. The load (weight, plus any external pull) is taken about the midpoint
// of the two centres of pressure and split into: the tangential force (friction 2 mu F), the
// torque about the grasp axis (torsional friction mu F (rho1 + rho2), rho = mean distance of
// the patch from its centre of pressure), combined on an ellipse; and the tilting torque about
// axes across the grasp (normal-pressure shift within the patches, F times their extents).
#pragma once
#include <cstdint>
#include <vector>

#include "algo/core/geometry.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/mesh/mesh.hpp"

namespace magpie::emu {

inline constexpr double kPadCompliance = 0.001;   // [m] surface within this of the pad face touches
inline constexpr double kMinPatchArea = 1.0e-6;   // [m^2] a patch smaller than 1 mm^2 is no contact
inline constexpr double kDefaultMu = 0.5;
inline constexpr double kDefaultGripForce = 40.0; // [N] per finger

struct HandPose {
  Vec3 center = Vec3::Zero();            // world: midpoint between the pad centres
  Vec3 approach = Vec3(0, 0, -1);        // world unit vector, palm -> fingertips (hand z)
  Vec3 closing = Vec3(1, 0, 0);          // world unit vector, hand x (re-orthogonalised to approach)
};
Pose3 hand_to_world(const HandPose& h);
HandPose hand_pose_of(const Pose3& hand_to_world);

enum class GraspReason { holds, too_wide, collision, no_contact, slips_translation, slips_rotation };
const char* grasp_reason_name(GraspReason r);

struct PadContact {
  bool touching = false;       // the finger met the mesh while closing
  double face_x = 0;           // where the pad face stopped, hand x [m]
  double area = 0;             // contact patch on the pad [m^2]
  Vec3 centre = Vec3::Zero();  // centre of pressure, hand frame
  double mean_radius = 0;      // torsional lever: mean distance of the patch from its centre [m]
};

struct GraspVerdict {
  bool closes = false;       // both pads met the object before closing fully
  double width = 0;          // final opening [m] (0 when nothing was between the pads)
  bool holds = false;
  GraspReason reason = GraspReason::no_contact;
  PadContact pads[2];        // [0] the pad at -x, [1] the pad at +x
  double tangential_load = 0, friction_capacity = 0;  // [N]
  double axis_torque = 0, torsion_capacity = 0;        // about the grasp axis [N m]
  double torque_margin = 0;  // torsion still available after the tangential load, minus axis_torque [N m]
  double tilt_torque = 0, tilt_capacity = 0;           // about axes across the grasp [N m]
  double load_ratio = 0;     // limit-surface utilisation: > 1 slips
};

// What the grasp judge needs of the object: its true mesh, centre of mass (mesh frame), mass.
struct GraspBody {
  const mesh::Mesh* mesh = nullptr;
  Vec3 com = Vec3::Zero();
  double mass = 0;
};

struct GraspLoad {
  Vec3 gravity = Vec3(0, 0, -9.81);   // world [m/s^2]
  Vec3 external = Vec3::Zero();        // world force at the centre of mass [N] (a person's pull)
};

// Where the two pads stop when the gripper closes from `opening` (hand frame x of each face).
struct PadStops {
  bool minus = false, plus = false;  // whether each pad meets anything before x = 0
  double minus_x = 0, plus_x = 0;     // face positions at first contact (minus_x <= plus_x)
};

// Reusable scratch so the emulator's physics step allocates nothing after reserve().
class GraspPhysics {
 public:
  // Sizes the scratch for `m` (and larger meshes never use this instance).
  void reserve(const mesh::Mesh& m);
  // Puts the mesh (at object_to_world) into the hand frame (at hand_to_world).
  void place(const mesh::Mesh& m, const Pose3& object_to_world, const Pose3& hand_to_world);

  // The following work on the mesh as last placed.
  PadStops pad_stops(const GripperModel& g, double opening) const;
  // Palm or a finger (pads at the given face positions) intersects the mesh; material within
  // `contact_tolerance` of a pad face is contact, not collision.
  bool hand_collides(const GripperModel& g, double minus_x, double plus_x, double contact_tolerance) const;
  // A point (hand frame) is inside the closed mesh (majority of three ray parities).
  bool inside(const Vec3& p) const;
  // Full verdict for closing from the max opening and lifting.
  GraspVerdict judge(const GraspBody& body, const Pose3& object_to_world, const Pose3& hand_to_world,
                     const GripperModel& g, double mu, double force, const GraspLoad& load);
  // Whether the pads, closed at minus_x / plus_x, hold the object (mesh placed with these
  // poses by place()): patches, friction and torque limits only, no collision checks.
  GraspVerdict hold(const GraspBody& body, const Pose3& object_to_world, const Pose3& hand_to_world,
                    const GripperModel& g, double minus_x, double plus_x, double mu, double force,
                    const GraspLoad& load) const;

 private:
  PadContact patch(const GripperModel& g, double face_x, int side) const;
  const mesh::Mesh* mesh_ = nullptr;
  std::vector<Vec3> v_;  // mesh vertices in the hand frame
};

// The pure entry point for tests and the grasp planner (allocates its own scratch; the mass
// gives the weight, the centre of mass comes from the closed mesh volume).
GraspVerdict judge_grasp(const mesh::Mesh& mesh, const Pose3& object_to_world, const HandPose& hand,
                         const GripperModel& gripper, double mass, double mu = kDefaultMu,
                         double force = kDefaultGripForce, const GraspLoad& load = {});

}  // namespace magpie::emu
