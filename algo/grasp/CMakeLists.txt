# Oriented-point PLY I/O (the modeling -> planning data contract). Its sources live in
# algo/pointcloud/, but algo/CMakeLists.txt only descends into grasp/ and model/, so it is
# defined here.
add_library(magpie_algo_pointcloud STATIC ../pointcloud/ply_io.cpp)
target_link_libraries(magpie_algo_pointcloud PUBLIC magpie_algo_core)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_pointcloud)
