// The emulator's world: the room, the desk, the person and the object's TRUE mesh and pose.
// Each physics step it lets the gripper's pads meet the true mesh, decides from it whether a
// lifted object stays in the hand, drops a lost one onto the desk or the floor, hands it to
// the person, checks the arm's links and hand against the desk and the object, and says
// whether the base's footprint collides. After load() a step allocates nothing.
#pragma once
#include <cstddef>
#include <string>

#include "algo/core/geometry.hpp"
#include "algo/mesh/mesh.hpp"
#include "boards/emulator/convex_collide.hpp"
#include "boards/emulator/devices.hpp"
#include "boards/emulator/grasp_physics.hpp"
#include "boards/emulator/scene.hpp"
#include "hal/board.hpp"

namespace magpie::emu {

enum class ObjectState { resting, gripped, held, falling, with_person };
const char* object_state_name(ObjectState s);

class World {
 public:
  explicit World(const hal::BoardDesc& desc);
  // Builds or loads the object's mesh, its mass and centre of mass, and sets it on the desk
  // by its lowest vertex. Allocates (init time only).
  Status load(const Scene& scene);
  bool loaded() const { return loaded_; }

  void step(double dt, EmuArm& arm, EmuGripper& gripper, const Pose2& base);
  // The joints' static holding torques [N m] at posture q on the base's true pose: the arm's
  // own links and hand as built (a few per cent off the description's nominal masses), and
  // the object while it is lifted in the hand (its TRUE mass at its TRUE centre of mass). No
  // dynamics: the firmware reads them with the arm still.
  JointVector holding_torques(const JointVector& q, const Pose2& base) const;
  const ArmModel& built_arm() const { return built_arm_; }
  // Whether the base footprint (a disc) at x, y meets a wall, an obstacle or the desk.
  bool base_blocked(double x, double y) const;

  // Frames from the arm's joints and the base's true pose.
  Pose3 arm_base_to_world(const Pose2& base) const;
  Pose3 flange_to_world(const JointVector& q, const Pose2& base) const;
  Pose3 hand_to_world(const JointVector& q, const Pose2& base) const;
  Pose3 camera_to_world(const JointVector& q, const Pose2& base) const;

  const Scene& scene() const { return scene_; }
  const mesh::Mesh& object_mesh() const { return mesh_; }
  const Pose3& object_pose() const { return object_pose_; }
  ObjectState object_state() const { return state_; }
  double object_mass() const { return body_.mass; }
  Vec3 object_com_world() const { return object_pose_ * body_.com; }
  const GraspVerdict& last_verdict() const { return verdict_; }
  bool arm_collision() const { return collision_ != nullptr; }
  const char* collision_what() const { return collision_ ? collision_ : "none"; }
  // The first collision since the scene was loaded: a touch in passing is over by the time
  // anyone asks, and it is the one that explains a failed approach.
  const char* first_collision() const { return first_collision_ ? first_collision_ : "none"; }
  double desk_height() const { return scene_.desk.box.height; }

  void set_grasp_slip_after(double s) { slip_after_s_ = s; }
  double grasp_slip_after() const { return slip_after_s_; }
  void set_mu(double mu) { mu_ = mu; }

  // One line for `status` / `world status`.
  void describe(char* out, std::size_t n) const;

 private:
  double support_height(const Vec2& xy) const;
  double lowest_z(const Pose3& pose) const;
  void settle(Pose3& pose) const;  // lowest vertex onto the support below
  void release();
  void step_object(double dt, const EmuGripper& gripper, const Pose3& hand);
  void step_grip(const EmuGripper& gripper, const Pose3& hand);
  const char* arm_collides(const JointVector& q, const Pose2& base, const EmuGripper& gripper, const Pose3& hand);
  bool near_object(const Pose3& hand, double margin) const;

  const hal::BoardDesc& desc_;
  ArmModel built_arm_;  // desc_.arm with the link and hand masses the emulated arm really has
  Scene scene_;
  mesh::Mesh mesh_;
  GraspBody body_;
  double radius_ = 0;  // object's bounding radius about its centre of mass
  Pose3 object_pose_ = Pose3::Identity();
  ObjectState state_ = ObjectState::resting;
  Pose3 grip_offset_ = Pose3::Identity();  // object in the hand frame while gripped
  double grip_minus_ = -1, grip_plus_ = -1; // pad stop positions (hand x) while gripped
  double held_s_ = 0;
  double fall_speed_ = 0;
  Mat3 verdict_hand_rot_ = Mat3::Zero();    // hand orientation when the hold was last judged
  bool judged_with_pull_ = false;
  double slip_after_s_ = 0;
  double mu_ = kDefaultMu;
  GraspPhysics physics_;
  GraspVerdict verdict_;
  const char* collision_ = nullptr;
  const char* first_collision_ = nullptr;
  bool loaded_ = false;
};

}  // namespace magpie::emu
