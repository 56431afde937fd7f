# The firmware: loop, scheduler, memory, console, mission, object library, CLI subcommands.
file(GLOB firmware_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
get_property(algo_libs GLOBAL PROPERTY MAGPIE_ALGO_LIBS)
add_library(magpie_firmware STATIC ${firmware_sources})
target_link_libraries(magpie_firmware PUBLIC magpie_hal ${algo_libs} magpie_algo_image magpie_algo_kinematics
  magpie_algo_core magpie_opencv)
target_compile_definitions(magpie_firmware PUBLIC MAGPIE_VERSION="${PROJECT_VERSION}")
