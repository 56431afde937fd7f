# Every tools/bench/bench_*.cpp is one benchmark program; `make bench` runs them all.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE magpie_all)
  target_compile_definitions(${name} PRIVATE MAGPIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
