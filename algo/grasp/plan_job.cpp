#include "algo/grasp/plan_job.hpp"

namespace magpie::grasp {

Status PlanJob::start(std::span<const pc::OrientedPoint> points, const PlanRequest& req,
                      const GraspPlanner::Robot& robot, Arena& arena) {
  auto m = build_voxel_model(points, req.voxel, arena);
  if (!m) return m.error();
  model_ = *m;
  auto h = build_hierarchy(model_, req.hierarchy, arena);
  if (!h) return h.error();
  hier_ = *h;
  scene_ = req.scene;
  if (req.default_scene) scene_.desk_edge_x = 0.5 * (model_.lo.x() + model_.hi.x()) - req.default_edge_distance;
  return planner_.start(model_, hier_, robot, scene_, req.planner, arena);
}

}  // namespace magpie::grasp
