#include "algo/grasp/grasp_json.hpp"

#include "algo/core/json.hpp"

namespace magpie::grasp {

std::string grasps_to_json(const PlanJob& job, const GripperModel& g, double time_ms) {
  std::string out;
  json::Writer w(out, true);
  const GraspPlanner& pl = job.planner();
  w.begin_object();
  w.key("version").value(1);
  w.key("frame").value("world");
  w.key("gripper").begin_object();
  w.key("max_opening").value(g.max_opening);
  w.key("pad_length").value(g.pad_length);
  w.key("pad_width").value(g.pad_width);
  w.key("finger_thickness").value(g.finger_thickness);
  w.key("finger_length").value(g.finger_length);
  w.key("palm").numbers(g.palm, 3);
  w.end_object();
  w.key("table_z").value(job.model().table_z);
  w.key("score_order").value("ascending");
  w.key("time_ms").value(time_ms);
  w.key("candidates").value(pl.stats().candidates);
  w.key("voxels").begin_object();
  w.key("A").value(static_cast<long long>(job.model().voxels.size()));
  w.key("B").value(job.hierarchy().kept_b);
  w.key("C").value(job.hierarchy().kept_c);
  w.end_object();
  if (pl.stats().cut) w.key("cut").value(true);
  if (pl.grasps().empty()) w.key("reason").value(pl.reason());
  w.key("grasps").begin_array();
  int rank = 1;
  for (const Grasp& gr : pl.grasps()) {
    w.begin_object();
    w.key("rank").value(rank++);
    w.key("center").numbers(gr.center.data(), 3);
    w.key("approach").numbers(gr.approach.data(), 3);
    w.key("closing").numbers(gr.closing.data(), 3);
    w.key("width").value(gr.width);
    w.key("score").value(gr.F);
    w.key("F1").value(gr.F1);
    w.key("F2").value(gr.F2);
    w.key("F3").value(gr.F3);
    const double base[3] = {gr.base.x, gr.base.y, gr.base.yaw};
    w.key("base_pose").numbers(base, 3);
    w.key("joints").numbers(gr.joints.data(), gr.joints.size());
    w.end_object();
  }
  w.end_array();
  w.end_object();
  out += "\n";
  return out;
}

}  // namespace magpie::grasp
