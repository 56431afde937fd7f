// Pictures of a plan: the voxel model (shaded by normal) with the best grasps' hand boxes as
// wireframes, from the front (-y), the side (+x) and above, side by side in one RGB image.
#pragma once
#include "algo/grasp/plan_job.hpp"
#include "algo/image/png_io.hpp"

namespace magpie::grasp {

img::Image8 render_plan(const PlanJob& job, const GripperModel& g, int max_grasps = 3, int view_px = 320);

}  // namespace magpie::grasp
