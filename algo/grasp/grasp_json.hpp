// The grasp list in the issue #5 JSON layout (ranked best first, world frame, hand frame as
// in hand.hpp), plus "reason" when the list is empty and "cut" when a deadline stopped it.
#pragma once
#include <string>

#include "algo/grasp/plan_job.hpp"

namespace magpie::grasp {

std::string grasps_to_json(const PlanJob& job, const GripperModel& g, double time_ms);

}  // namespace magpie::grasp
