cmake_minimum_required(VERSION 3.25)
project(magpie VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(MAGPIE_BOARD "emulator" CACHE STRING "board folder under boards/")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_library(CCD_LIBRARY ccd REQUIRED)
find_path(CCD_INCLUDE_DIR ccd/ccd.h REQUIRED)

# OpenCV from Debian's static archives (one self-contained binary). imgcodecs is not used:
# its static archive drags in GDAL and OpenEXR; PNG goes through libpng (algo/image).
set(OPENCV_INCLUDE_DIR /usr/include/opencv4)
add_library(magpie_opencv INTERFACE)
target_include_directories(magpie_opencv SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
target_link_libraries(magpie_opencv INTERFACE
  -Wl,-Bstatic opencv_calib3d opencv_features2d opencv_flann opencv_video opencv_imgproc opencv_core z
  -Wl,-Bdynamic tbb GLX lapack blas dl)

# Warnings as errors on project code only.
add_library(magpie_warnings INTERFACE)
target_compile_options(magpie_warnings INTERFACE -Wall -Wextra -Werror)

add_library(magpie_deps INTERFACE)
target_include_directories(magpie_deps INTERFACE ${CMAKE_SOURCE_DIR})
target_include_directories(magpie_deps SYSTEM INTERFACE ${CCD_INCLUDE_DIR})
target_link_libraries(magpie_deps INTERFACE Eigen3::Eigen magpie_warnings)

add_subdirectory(algo)
add_subdirectory(hal)
add_subdirectory(firmware)
add_subdirectory(boards/${MAGPIE_BOARD})

# Everything a test, a benchmark or the executable links against.
get_property(MAGPIE_ALGO_LIBS GLOBAL PROPERTY MAGPIE_ALGO_LIBS)
add_library(magpie_all INTERFACE)
target_link_libraries(magpie_all INTERFACE magpie_board_${MAGPIE_BOARD} magpie_firmware magpie_hal
  ${MAGPIE_ALGO_LIBS} magpie_algo_image magpie_algo_kinematics magpie_algo_core
  magpie_opencv ${CCD_LIBRARY} Threads::Threads -static-libstdc++ -static-libgcc)

# The one firmware executable: build/magpie.
add_executable(magpie boards/${MAGPIE_BOARD}/main.cpp)
target_link_libraries(magpie PRIVATE magpie_all)
# Bind every symbol at load: no lazy PLT resolution landing inside a task's first run.
target_link_options(magpie PRIVATE -Wl,-z,now)
set_target_properties(magpie PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(tools)
