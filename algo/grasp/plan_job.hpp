// One planning job end to end: oriented points -> voxel model -> hierarchy -> grasp search,
// everything in the job's arena, resumable by step(budget) (the firmware runs it as a
// background job; the CLI and the bench drive it to completion or a deadline).
#pragma once
#include <span>

#include "algo/grasp/planner.hpp"

namespace magpie::grasp {

struct PlanRequest {
  VoxelParams voxel;
  HierarchyParams hierarchy;
  PlannerParams planner;
  Scene scene;
  // No scene given: the desk's front edge 0.30 m from the object's centre towards -x, the base
  // on the floor at floor_z beyond it.
  bool default_scene = true;
  double default_edge_distance = 0.30;
};

class PlanJob {
 public:
  // Builds the models (the expensive part of a small object is here too: counted as planning).
  Status start(std::span<const pc::OrientedPoint> points, const PlanRequest& req,
               const GraspPlanner::Robot& robot, Arena& arena);
  StepState step(const Budget& b) { return planner_.step(b); }
  const VoxelModel& model() const { return model_; }
  const Hierarchy& hierarchy() const { return hier_; }
  const GraspPlanner& planner() const { return planner_; }
  GraspPlanner& planner() { return planner_; }
  const Scene& scene() const { return scene_; }

 private:
  VoxelModel model_;
  Hierarchy hier_;
  Scene scene_;
  GraspPlanner planner_;
};

}  // namespace magpie::grasp
