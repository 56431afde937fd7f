#include "boards/emulator/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "algo/kinematics/forward.hpp"
#include "algo/kinematics/payload.hpp"
#include "algo/mesh/builtin_objects.hpp"
#include "algo/mesh/mass_properties.hpp"

namespace magpie::emu {

const char* object_state_name(ObjectState s) {
  switch (s) {
    case ObjectState::resting: return "resting";
    case ObjectState::gripped: return "gripped";
    case ObjectState::held: return "held";
    case ObjectState::falling: return "falling";
    case ObjectState::with_person: return "with_person";
  }
  return "?";
}

namespace {

constexpr double kGravity = 9.81;
constexpr double kLiftClearance = 0.002;   // object counts as lifted this far above its support [m]
constexpr double kRejudgeAngle = 0.035;    // re-judge the hold after the hand turns ~2 degrees [rad]
constexpr double kPersonReach = 0.6;       // the person takes an object this close (horizontally) [m]

// Published masses of the real YCB objects (../shared/data/README.md): the scans are hollow
// shells, so volume x density would be wrong for them.
struct KnownMass {
  const char* folder;
  double kg;
};
constexpr KnownMass kYcbMasses[] = {{"003_cracker_box", 0.411},   {"005_tomato_soup_can", 0.349},
                                    {"006_mustard_bottle", 0.603}, {"010_potted_meat_can", 0.370},
                                    {"035_power_drill", 0.895},    {"011_banana", 0.066},
                                    {"013_apple", 0.068}};

Pose3 planar(double x, double y, double z, double yaw) {
  Pose3 t = Pose3::Identity();
  t.translate(Vec3(x, y, z));
  t.rotate(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  return t;
}

OrientedBox floor_box(const FloorBox& b) {
  OrientedBox o;
  o.pose = planar(b.center.x(), b.center.y(), 0.5 * b.height, b.yaw);
  o.half = Vec3(0.5 * b.size.x(), 0.5 * b.size.y(), 0.5 * b.height);
  return o;
}

// Distance from p to a yawed rectangle (0 inside).
double rect_distance(const FloorBox& b, const Vec2& p) {
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const Vec2 d = p - b.center;
  const double lx = std::abs(c * d.x() + s * d.y()) - 0.5 * b.size.x();
  const double ly = std::abs(-s * d.x() + c * d.y()) - 0.5 * b.size.y();
  return std::hypot(std::max(lx, 0.0), std::max(ly, 0.0));
}

double segment_distance(const Vec2& a, const Vec2& b, const Vec2& p) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

World::World(const hal::BoardDesc& desc) : desc_(desc), built_arm_(desc.arm) {
  // The emulated arm is not built exactly to its description: each link and the hand weigh a
  // few per cent more or less than the nominal masses the firmware predicts its torques from.
  constexpr std::array<double, kArmJoints> kBuilt{1.04, 0.97, 1.03, 0.96, 1.05, 0.98};
  for (int i = 0; i < kArmJoints; ++i) built_arm_.link_mass[static_cast<std::size_t>(i)] *= kBuilt[static_cast<std::size_t>(i)];
  built_arm_.tool_mass *= 1.03;
}

JointVector World::holding_torques(const JointVector& q, const Pose2& base) const {
  const kin::LinkFrames f = kin::link_frames(built_arm_, q);
  JointVector tau = kin::arm_weight_torques(built_arm_, f);
  if (loaded_ && state_ == ObjectState::held) {
    const Vec3 com = arm_base_to_world(base).inverse(Eigen::Isometry) * object_com_world();
    kin::add_point_load(f, kArmJoints, com, body_.mass, tau);
  }
  return tau;
}

Status World::load(const Scene& scene) {
  scene_ = scene;
  const std::string path = resolve_mesh_path(scene);
  if (path.rfind("builtin:", 0) == 0) {
    auto m = mesh::make_builtin(std::string_view(path).substr(8), scene.object.texture_seed);
    if (!m) return m.error();
    mesh_ = std::move(*m);
  } else {
    auto m = mesh::load_obj(path);
    if (!m) return m.error();
    mesh_ = std::move(*m);
  }
  double mass = scene.object.mass;
  for (const auto& k : kYcbMasses)
    if (mass <= 0 && path.find(k.folder) != std::string::npos) mass = k.kg;
  auto mp = mass > 0 ? mesh::mass_properties_from_mass(mesh_, mass)
                     : mesh::mass_properties_from_density(mesh_, scene.object.density);
  if (!mp) return Error::make(mp.error().code, "object %s: %s", path.c_str(), mp.error().text);
  body_.mesh = &mesh_;
  body_.mass = mp->mass;
  body_.com = mp->com;
  radius_ = 0;
  for (const auto& v : mesh_.vertices) radius_ = std::max(radius_, (v.cast<double>() - body_.com).norm());

  // On the desk: the bounds' centre over the given spot, the lowest vertex on the desk top.
  const Desk& d = scene.desk;
  const Vec2 at = d.box.center + Eigen::Rotation2Dd(d.box.yaw) * Vec2(scene.object.x, scene.object.y);
  Pose3 pose = planar(0, 0, 0, d.box.yaw + scene.object.yaw);
  const mesh::Aabb b = mesh::bounds(mesh_, pose);
  const Vec3 centre = b.centre().cast<double>();
  pose.pretranslate(Vec3(at.x() - centre.x(), at.y() - centre.y(), d.box.height - b.lo.z()));
  object_pose_ = pose;
  state_ = ObjectState::resting;
  held_s_ = fall_speed_ = 0;
  slip_after_s_ = scene.faults.grasp_slip_after_s;
  physics_.reserve(mesh_);
  verdict_ = GraspVerdict{};
  collision_ = nullptr;
  first_collision_ = nullptr;
  loaded_ = true;
  return {};
}

// ---- frames --------------------------------------------------------------------------------
Pose3 World::arm_base_to_world(const Pose2& base) const {
  Pose3 t = planar(base.x, base.y, 0, base.yaw);
  t.translate(Vec3(desc_.arm.mount_x, 0, desc_.arm.mount_height));
  return t;
}

Pose3 World::flange_to_world(const JointVector& q, const Pose2& base) const {
  return arm_base_to_world(base) * kin::flange_pose(desc_.arm, q);
}

Pose3 World::hand_to_world(const JointVector& q, const Pose2& base) const {
  Pose3 t = flange_to_world(q, base);
  t.translate(Vec3(0, 0, desc_.gripper.flange_to_tip - 0.5 * desc_.gripper.pad_length));
  return t;
}

Pose3 World::camera_to_world(const JointVector& q, const Pose2& base) const {
  const CameraModel& c = desc_.camera;
  Pose3 mount = Pose3::Identity();
  mount.translate(Vec3(c.mount_xyz[0], c.mount_xyz[1], c.mount_xyz[2]));
  mount.rotate(Eigen::AngleAxisd(c.mount_rpy[2], Vec3::UnitZ()) * Eigen::AngleAxisd(c.mount_rpy[1], Vec3::UnitY()) *
               Eigen::AngleAxisd(c.mount_rpy[0], Vec3::UnitX()));
  return flange_to_world(q, base) * mount;
}

// ---- floor plan ----------------------------------------------------------------------------
bool World::base_blocked(double x, double y) const {
  const Vec2 p(x, y);
  const double r = desc_.base.radius;
  for (const Wall& w : scene_.walls)
    if (segment_distance(w.a, w.b, p) < r + 0.5 * w.thickness) return true;
  for (const FloorBox& o : scene_.obstacles)
    if (rect_distance(o, p) < r) return true;
  return rect_distance(scene_.desk.box, p) < r;
}

double World::support_height(const Vec2& xy) const {
  double h = 0;
  if (rect_distance(scene_.desk.box, xy) == 0) h = scene_.desk.box.height;
  for (const FloorBox& o : scene_.obstacles)
    if (rect_distance(o, xy) == 0) h = std::max(h, o.height);
  return h;
}

double World::lowest_z(const Pose3& pose) const {
  double lo = 1e9;
  const Mat3 r = pose.linear();
  const double tz = pose.translation().z();
  for (const auto& v : mesh_.vertices) lo = std::min(lo, r.row(2).dot(v.cast<double>()) + tz);
  return lo;
}

void World::settle(Pose3& pose) const {
  const Vec3 com = pose * body_.com;
  const double floor_z = support_height(Vec2(com.x(), com.y()));
  pose.pretranslate(Vec3(0, 0, floor_z - lowest_z(pose)));
}

// ---- object --------------------------------------------------------------------------------
bool World::near_object(const Pose3& hand, double margin) const {
  const double reach = desc_.gripper.finger_length + 0.5 * desc_.gripper.max_opening + desc_.gripper.palm[2];
  return (hand.translation() - object_com_world()).norm() < radius_ + reach + margin;
}

void World::release() {
  const Vec3 com = object_com_world();
  const Vec2 to_person = scene_.person.position - Vec2(com.x(), com.y());
  const bool person_takes = state_ == ObjectState::held && to_person.norm() < kPersonReach &&
                            std::abs(com.z() - scene_.person.hand_height) < 0.4;
  if (person_takes) state_ = ObjectState::with_person;
  else if (state_ == ObjectState::gripped) state_ = ObjectState::resting;
  else state_ = ObjectState::falling;
  fall_speed_ = 0;
  grip_minus_ = grip_plus_ = -1;
}

void World::step_grip(const EmuGripper& gripper, const Pose3& hand) {
  const hal::GripperState gs = gripper.state();
  const bool squeezing = gs.contact[0] && gs.contact[1] && gs.force[0] > 0;
  if (state_ == ObjectState::resting && squeezing) {
    grip_offset_ = hand.inverse(Eigen::Isometry) * object_pose_;
    grip_minus_ = gripper.pad_half(0);
    grip_plus_ = gripper.pad_half(1);
    state_ = ObjectState::gripped;
    held_s_ = 0;
    verdict_hand_rot_ = Mat3::Zero();  // judge again once lifted
  } else if ((state_ == ObjectState::gripped || state_ == ObjectState::held) && !(gs.contact[0] && gs.contact[1])) {
    release();
  }
}

void World::step_object(double dt, const EmuGripper& gripper, const Pose3& hand) {
  if (state_ == ObjectState::gripped || state_ == ObjectState::held) {
    held_s_ += dt;
    const Pose3 candidate = hand * grip_offset_;
    const Vec3 com = candidate * body_.com;
    const bool lifted = lowest_z(candidate) > support_height(Vec2(com.x(), com.y())) + kLiftClearance;
    if (!lifted) {
      object_pose_ = candidate;
      settle(object_pose_);  // the support carries it; the hand slides it at most
      state_ = ObjectState::gripped;
      return;
    }
    // Lifted: gravity (and the person's pull at handover) against the true contacts.
    const Vec2 to_person = scene_.person.position - Vec2(com.x(), com.y());
    GraspLoad load;
    if (to_person.norm() < kPersonReach && to_person.norm() > 1e-6)
      load.external = scene_.person.pull * Vec3(to_person.x(), to_person.y(), 0).normalized();
    const Mat3 dr = verdict_hand_rot_.transpose() * hand.linear();
    const bool turned = std::acos(std::clamp(0.5 * (dr.trace() - 1.0), -1.0, 1.0)) > kRejudgeAngle;
    const bool pulled = load.external.squaredNorm() > 0;
    const bool pull_changed = pulled != judged_with_pull_;
    if (state_ == ObjectState::gripped || turned || pull_changed) {
      physics_.place(mesh_, candidate, hand);
      const double force = gripper.commanded_force();
      verdict_ = physics_.hold(body_, candidate, hand, desc_.gripper, -grip_minus_, grip_plus_, mu_, force, load);
      verdict_hand_rot_ = hand.linear();
      judged_with_pull_ = pulled;
    }
    const bool slip_fault = slip_after_s_ > 0 && held_s_ >= slip_after_s_;
    if (!verdict_.holds || slip_fault) {
      state_ = ObjectState::held;  // it was lifted: it falls rather than staying on the desk
      release();
      return;
    }
    object_pose_ = candidate;
    state_ = ObjectState::held;
    return;
  }
  if (state_ == ObjectState::falling) {
    fall_speed_ += kGravity * dt;
    object_pose_.pretranslate(Vec3(0, 0, -fall_speed_ * dt));
    const Vec3 com = object_com_world();
    if (lowest_z(object_pose_) <= support_height(Vec2(com.x(), com.y()))) {
      settle(object_pose_);
      state_ = ObjectState::resting;
      fall_speed_ = 0;
    }
  }
}

// ---- arm collisions ------------------------------------------------------------------------
const char* World::arm_collides(const JointVector& q, const Pose2& base, const EmuGripper& gripper, const Pose3& hand) {
  static constexpr const char* kLinkNames[] = {"link1", "link2", "link3", "link4", "link5", "link6"};
  const Pose3 root = arm_base_to_world(base);
  const kin::LinkFrames frames = kin::link_frames(desc_.arm, q);
  const OrientedBox desk = floor_box(scene_.desk.box);
  const bool object_free = state_ == ObjectState::resting || state_ == ObjectState::falling;
  // Links 2..6 as capsules between successive frame origins (link 1 stands inside the base).
  for (int i = 1; i < kArmJoints; ++i) {
    const Capsule c{root * frames[i].translation(), root * frames[i + 1].translation(), desc_.arm.link_radius};
    if (intersects(c, desk)) return kLinkNames[i];
    for (const FloorBox& o : scene_.obstacles)
      if (intersects(c, floor_box(o))) return kLinkNames[i];
    if (object_free && point_segment_distance(object_com_world(), c.a, c.b) < radius_ + c.radius) {
      for (const auto& f : mesh_.faces) {
        const Triangle t{object_pose_ * mesh_.vertices[f[0]].cast<double>(), object_pose_ * mesh_.vertices[f[1]].cast<double>(),
                         object_pose_ * mesh_.vertices[f[2]].cast<double>()};
        if (intersects(c, t)) return kLinkNames[i];
      }
    }
  }
  // The hand: palm and fingers against the desk, then exactly against the object's mesh.
  const GripperModel& g = desc_.gripper;
  const double back = 0.5 * g.pad_length - g.finger_length;
  OrientedBox palm;
  palm.pose = hand * Pose3(Eigen::Translation3d(0, 0, back - 0.5 * g.palm[2]));
  palm.half = Vec3(0.5 * g.palm[0], 0.5 * g.palm[1], 0.5 * g.palm[2]);
  if (intersects(palm, desk)) return "palm";
  for (int side = 0; side < 2; ++side) {
    const double inner = side == 0 ? -gripper.pad_half(0) : gripper.pad_half(1);
    const double sign = side == 0 ? -1.0 : 1.0;
    OrientedBox finger;
    finger.pose = hand * Pose3(Eigen::Translation3d(inner + sign * 0.5 * g.finger_thickness, 0, back + 0.5 * g.finger_length));
    finger.half = Vec3(0.5 * g.finger_thickness, 0.5 * g.pad_width, 0.5 * g.finger_length);
    if (intersects(finger, desk)) return "finger";
  }
  if (object_free && near_object(hand, 0.0)) {
    physics_.place(mesh_, object_pose_, hand);
    // Pads resting on the surface (within the pad compliance) are contact, not collision.
    if (physics_.hand_collides(g, -gripper.pad_half(0), gripper.pad_half(1), 1.5 * kPadCompliance)) return "hand/object";
  }
  return nullptr;
}

// ---- step ----------------------------------------------------------------------------------
void World::step(double dt, EmuArm& arm, EmuGripper& gripper, const Pose2& base) {
  if (!loaded_) {
    gripper.step(dt, -1.0, -1.0);
    return;
  }
  const Pose3 hand = hand_to_world(arm.state().q, base);
  double stop_minus = -1, stop_plus = -1;
  if (state_ == ObjectState::gripped || state_ == ObjectState::held) {
    stop_minus = grip_minus_;
    stop_plus = grip_plus_;
  } else if (state_ == ObjectState::resting && near_object(hand, 0.0)) {
    physics_.place(mesh_, object_pose_, hand);
    const PadStops s = physics_.pad_stops(desc_.gripper, 2.0 * std::max(gripper.pad_half(0), gripper.pad_half(1)));
    // A pad already past the surface stays where it is (that is a collision, reported below).
    if (s.minus) stop_minus = std::min(-s.minus_x, gripper.pad_half(0));
    if (s.plus) stop_plus = std::min(s.plus_x, gripper.pad_half(1));
  }
  gripper.step(dt, stop_minus, stop_plus);
  step_grip(gripper, hand);
  step_object(dt, gripper, hand);
  collision_ = arm_collides(arm.state().q, base, gripper, hand);
  if (collision_ && !first_collision_) first_collision_ = collision_;
  arm.set_collision(collision_ != nullptr);
}

void World::describe(char* out, std::size_t n) const {
  const Vec3 p = object_pose_.translation();
  const Vec3 c = object_com_world();
  const double yaw = std::atan2(object_pose_.linear()(1, 0), object_pose_.linear()(0, 0));
  std::snprintf(out, n, "object=%s state=%s pos=%.4f,%.4f,%.4f yaw=%.3f com_z=%.4f mass=%.3f verdict=%s collision=%s first_collision=%s",
                mesh_.name.c_str(), object_state_name(state_), p.x(), p.y(), p.z(), yaw, c.z(), body_.mass,
                grasp_reason_name(verdict_.reason), collision_what(), first_collision());
}

}  // namespace magpie::emu
