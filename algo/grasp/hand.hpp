// The parallel-jaw hand as boxes in its own frame (issue #5 conventions): origin P1 midway
// between the pad centres, x = closing, z = approach (palm -> fingertips), y = z x x. Pads are
// the planes x = +-width/2 over z in [-pad_length/2, pad_length/2], y in [-pad_width/2, pad_width/2].
#pragma once
#include <array>

#include "algo/core/geometry.hpp"
#include "algo/core/robot_model.hpp"
#include "algo/grasp/hierarchy.hpp"

namespace magpie::grasp {

struct Box {
  Vec3 centre;   // world
  Mat3 axes;     // columns: box axes in world
  Vec3 half;     // half extents along the axes
};

struct HandPose {
  Vec3 centre;
  Vec3 closing;   // x
  Vec3 approach;  // z
  Mat3 rotation() const;  // columns x, y, z
};

// Finger +x, finger -x and palm boxes with the fingers `opening` apart, each swept back along
// -approach by `sweep` (the approach path from that far back; 0 = the pose only).
std::array<Box, 3> hand_boxes(const GripperModel& g, const HandPose& pose, double opening, double sweep);

// The same hand as the model's voxels see it on the way in: the fingers standing `opening` apart
// grown by `margin` all round, except that inward they reach only to `inner` apart (the planner's
// finger clearance off the contacts: opening is inner plus twice the margin where the gripper
// allows); the palm grown by `margin` across (+-x, +-y), its front face and centre line, which
// the collision tests and the planner's certificates walk, as they were. Wider than the hand
// wherever it passes the object, never nearer the contacts than `inner`: it meets every voxel cube
// the fingers at `inner` would, and what stands up to `margin` beyond the model's surface besides.
// margin 0 and inner == opening: hand_boxes.
std::array<Box, 3> hand_boxes_for_model(const GripperModel& g, const HandPose& pose, double inner, double opening,
                                        double sweep, double margin);

// True only when hand_collides is certainly true, from its cheapest tests: a box below the desk
// top, or one of the first `palm_samples` points of the palm's centre line, walked from its
// front face back, in a solid cell of the model. False says nothing (hand_collides decides).
bool hand_collides_quick(const std::array<Box, 3>& boxes, const VoxelModel& m, int palm_samples);

// True when any box meets the desk (the half-space below table_z) or a voxel cube of the model.
// The C cells' bounding spheres cull whole groups of voxels; a centre test decides the clear
// voxel cases and the rest go to libccd's GJK.
bool hand_collides(const std::array<Box, 3>& boxes, const VoxelModel& m, const Hierarchy& h);
// The same with the hand's boxes against the desk (the site's, known exactly) and `model_boxes`
// (hand_boxes_for_model: allowing for the model's surface error) against the model.
bool hand_collides(const std::array<Box, 3>& boxes, const std::array<Box, 3>& model_boxes, const VoxelModel& m,
                   const Hierarchy& h);

// Flange pose in the world: same axes as the hand, origin flange_to_tip behind the fingertips.
Pose3 flange_from_hand(const GripperModel& g, const HandPose& pose);

}  // namespace magpie::grasp
