# One Catch2 executable per area (tests/<area>/*.cpp); every TEST_CASE becomes a ctest test.
include(/usr/lib/cmake/Catch2/Catch.cmake)

add_library(magpie_catch_main STATIC support/catch_main.cpp support/test_data.cpp)
target_link_libraries(magpie_catch_main PUBLIC magpie_all)
target_compile_definitions(magpie_catch_main PUBLIC MAGPIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

set(MAGPIE_TEST_AREAS core hal nav firmware emulator grasp model scenario)
foreach(area ${MAGPIE_TEST_AREAS})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(sources)
    add_executable(test_${area} ${sources})
    target_link_libraries(test_${area} PRIVATE magpie_catch_main)
    catch_discover_tests(test_${area} TEST_PREFIX "${area}:" WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
                         EXTRA_ARGS --warn NoTests
                         PROPERTIES TIMEOUT 300)
  endif()
endforeach()

# The binary itself: the demo script passes (exit 0); a script with a rejected line exits 1.
add_test(NAME cli:run_demo_script COMMAND magpie run --script ${CMAKE_SOURCE_DIR}/tools/demo.script
         --out ${CMAKE_BINARY_DIR}/test-tmp/cli-demo)
add_test(NAME cli:run_failing_script COMMAND magpie run --script ${CMAKE_CURRENT_SOURCE_DIR}/scenario/failing.script
         --out ${CMAKE_BINARY_DIR}/test-tmp/cli-fail)
set_tests_properties(cli:run_failing_script PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli:bad_option COMMAND magpie run --console carrier-pigeon)
set_tests_properties(cli:bad_option PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli:stdio_eof_ends_run COMMAND sh -c "printf 'version\\nstatus\\n' | $<TARGET_FILE:magpie> run --out ${CMAKE_BINARY_DIR}/test-tmp/cli-stdio | grep -c '^ok' | grep -qx 2")
# The pty console driven by pyserial, a client nobody here wrote.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
add_test(NAME cli:pty_pyserial_client COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/console/magpie_console.py
         --spawn $<TARGET_FILE:magpie> -c version -c status -c "arm home" -c "wait arm")
set_tests_properties(cli:pty_pyserial_client PROPERTIES WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
# `magpie render --scene`: the emulator's own world seen from a ring, with its cameras and truth.
add_test(NAME cli:render_scene COMMAND sh -c "rm -rf render-scene && $<TARGET_FILE:magpie> render --scene ${CMAKE_CURRENT_SOURCE_DIR}/scenario/default_scene.json --views 3 --radius 0.3 --elevation 35 --out render-scene && test -s render-scene/view_002.png && head -1 render-scene/cameras_par.txt | grep -qx 3 && grep -q table_z render-scene/scene.json")
set_tests_properties(cli:render_scene PROPERTIES WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
# The console over CAN through the robot's SLCAN adapter role on a pty, driven by python-can.
add_test(NAME cli:slcan_python_can_client COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/console/magpie_console.py
         --spawn $<TARGET_FILE:magpie> --via slcan -c version -c status -c can -c "arm home" -c "wait arm")
set_tests_properties(cli:slcan_python_can_client PROPERTIES WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
add_test(NAME cli:socketcan_missing_interface COMMAND sh -c "$<TARGET_FILE:magpie> run --console socketcan:nosuchcan0 --out socketcan-out 2>&1 | grep -Eq 'error:(11 socketcan: this kernel has no AF_CAN|10 socketcan: no CAN interface .nosuchcan0.)'")
set_tests_properties(cli:socketcan_missing_interface PROPERTIES WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
