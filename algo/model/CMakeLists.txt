# Autonomous object modeling: images -> camera poses (SfM + bundle adjustment) -> dense oriented points.
add_library(magpie_algo_model STATIC
  par_file.cpp
  frame_source.cpp
  tracker.cpp
  sift_features.cpp
  pair_matcher.cpp
  track_builder.cpp
  bundle_adjust.cpp
  sfm.cpp
  pose_eval.cpp
  dense.cpp
  desk_segment.cpp
  standing_parts.cpp
  layer_check.cpp
  point_refine.cpp
  expand.cpp
  normal_pass.cpp
  visibility_filter.cpp
  object_texture.cpp
  model_job.cpp
  model_output.cpp)
# magpie_algo_pointcloud (OrientedPoint, PLY) is defined by algo/grasp/CMakeLists.txt.
target_link_libraries(magpie_algo_model PUBLIC magpie_algo_pointcloud magpie_algo_image magpie_algo_core magpie_opencv)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_model)
