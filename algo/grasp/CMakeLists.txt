# Oriented-point PLY I/O (the modeling -> planning data contract). Its sources live in
# algo/pointcloud/, but algo/CMakeLists.txt only descends into grasp/ and model/, so it is
# defined here.
add_library(magpie_algo_pointcloud STATIC ../pointcloud/ply_io.cpp)
target_link_libraries(magpie_algo_pointcloud PUBLIC magpie_algo_core)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_pointcloud)

# Voxel model, A/B/C hierarchy and the grasp planner (issue #5).
add_library(magpie_algo_grasp STATIC voxel_model.cpp hierarchy.cpp hand.cpp reach.cpp manip_bound.cpp planner.cpp
  sample_shapes.cpp plan_job.cpp grasp_json.cpp render.cpp)
target_link_libraries(magpie_algo_grasp PUBLIC magpie_algo_pointcloud magpie_algo_kinematics magpie_algo_core
  magpie_algo_image magpie_opencv ${CCD_LIBRARY})
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_grasp)
# The planner's inner loops (footprints, cell culls) are written for the vectoriser, which
# -O2's cost model mostly leaves alone: -O3 takes the search from 230M to 200M instructions on
# the cracker box. No fast-math: results stay those of IEEE arithmetic.
set_source_files_properties(planner.cpp hand.cpp reach.cpp manip_bound.cpp PROPERTIES COMPILE_OPTIONS "-O3")
