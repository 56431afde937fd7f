# Pure algorithms: no hardware, no clock, no global state.
add_library(magpie_algo_core STATIC core/result.cpp core/arena.cpp core/json.cpp core/joint_line.cpp)
target_link_libraries(magpie_algo_core PUBLIC magpie_deps)

add_library(magpie_algo_kinematics STATIC kinematics/forward.cpp kinematics/payload.cpp)
target_link_libraries(magpie_algo_kinematics PUBLIC magpie_algo_core)

add_library(magpie_algo_image STATIC image/png_io.cpp)
target_link_libraries(magpie_algo_image PUBLIC magpie_algo_core PNG::PNG)

add_library(magpie_algo_mesh STATIC mesh/obj_loader.cpp mesh/mesh_geometry.cpp mesh/surface_sampling.cpp
  mesh/mass_properties.cpp mesh/builtin_objects.cpp mesh/procedural_texture.cpp)
target_link_libraries(magpie_algo_mesh PUBLIC magpie_algo_image magpie_algo_core)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_mesh)

add_library(magpie_algo_nav STATIC nav/floor_map.cpp nav/potential_field.cpp nav/route.cpp)
target_link_libraries(magpie_algo_nav PUBLIC magpie_algo_core)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_nav)

# Each larger module keeps its own list beside its sources.
# A module registers its library with:
#   set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_<mod>)
set(MAGPIE_MODULES "grasp;model" CACHE STRING "larger algo modules to build")
foreach(mod ${MAGPIE_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()

# Capture viewpoints for modeling: needs algo/grasp (solve_ik), so it comes after the modules.
add_library(magpie_algo_capture STATIC capture/capture_plan.cpp)
target_link_libraries(magpie_algo_capture PUBLIC magpie_algo_grasp magpie_algo_kinematics magpie_algo_core)
set_property(GLOBAL APPEND PROPERTY MAGPIE_ALGO_LIBS magpie_algo_capture)
