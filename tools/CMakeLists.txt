# Host-side helpers are scripts (python3) and benchmarks; benchmarks build here.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
