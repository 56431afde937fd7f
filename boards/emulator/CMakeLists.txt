# The in-process emulator board (everything here but main.cpp).
file(GLOB emulator_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM emulator_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(magpie_board_emulator STATIC ${emulator_sources})
target_link_libraries(magpie_board_emulator PUBLIC magpie_firmware magpie_hal magpie_algo_kinematics magpie_algo_mesh
  magpie_algo_image magpie_algo_core magpie_opencv ${CCD_LIBRARY})
