add_library(magpie_hal STATIC drivers/posix_storage.cpp drivers/fd_serial.cpp drivers/memory_serial.cpp
            drivers/slcan.cpp drivers/socketcan.cpp drivers/memory_can.cpp drivers/canopen_nmt.cpp
            drivers/v4l2_camera.cpp drivers/cia402.cpp drivers/cia402_master.cpp drivers/can_arm.cpp
            drivers/can_gripper.cpp drivers/can_wheels.cpp drivers/can_base.cpp drivers/can_bits.cpp)
target_link_libraries(magpie_hal PUBLIC magpie_algo_core)
