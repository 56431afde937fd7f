// The emulator board's description. Defaults follow a UFactory xArm6 (xarm6.urdf.xacro) on a
// small differential-drive base; the gripper is a generic 85 mm parallel jaw.
#pragma once
#include "algo/core/geometry.hpp"
#include "hal/board.hpp"

namespace magpie::emu {

// The joint drives' position encoders: 20 bits per turn of the joint.
inline constexpr double kJointCountsPerRad = 1048576.0 / (2 * kPi);
// The wheel drives' encoders: 16 bits per turn of the wheel (0.008 mm of travel a count).
inline constexpr double kWheelCountsPerRad = 65536.0 / (2 * kPi);
// The gripper drive's position: the jaws' opening in micrometres.
inline constexpr double kGripperCountsPerM = 1e6;

inline constexpr hal::BoardDesc kEmulatorBoard{
    .name = "emulator",
    .arm =
        {.joints = {{
             // alpha_{i-1}, a_{i-1}, d_i, theta offset, lo, hi, vmax, amax
             {0.0, 0.0, 0.267, 0.0, -2 * kPi, 2 * kPi, 3.14, 10.0},
             {-kPi / 2, 0.0, 0.0, -1.3849, -2.059, 2.0944, 3.14, 10.0},
             {0.0, 0.289489, 0.0, 1.3849, -3.927, 0.19198, 3.14, 10.0},
             {-kPi / 2, 0.0775, 0.3425, 0.0, -2 * kPi, 2 * kPi, 3.14, 10.0},
             {kPi / 2, 0.0, 0.0, 0.0, -1.69297, kPi, 3.14, 10.0},
             {-kPi / 2, 0.076, 0.097, 0.0, -2 * kPi, 2 * kPi, 3.14, 10.0},
         }},
         .mount_height = 0.40,
         .mount_x = 0.10,
         .link_radius = 0.04,
         // xarm6.urdf.xacro's link masses; the hand a 0.8 kg parallel jaw 60 mm ahead of
         // the flange (the emulated arm is built a few per cent off these, world.cpp).
         .link_mass = {2.16, 1.71, 1.38, 1.70, 1.17, 0.17},
         .tool_mass = 0.80,
         .tool_com_z = 0.060},
    .gripper = {.max_opening = 0.085,
                .pad_length = 0.030,
                .pad_width = 0.020,
                .finger_thickness = 0.008,
                .finger_length = 0.045,
                .palm = {0.110, 0.030, 0.060},
                // palm back face (flange) is finger_length - pad_length/2 + palm depth behind P1
                .flange_to_tip = 0.105,
                .max_force = 40.0,
                .speed = 0.05},
    // Wrist camera looks along the approach axis, 75 mm off the closing axis, 30 mm ahead
    // of the flange, so the fingers stay out of the view's centre.
    .camera = {.width = 640,
               .height = 480,
               .fx = 615.0,
               .fy = 615.0,
               .cx = 319.5,
               .cy = 239.5,
               .mount_xyz = {0.0, -0.075, 0.030},
               .mount_rpy = {0.0, 0.0, 0.0}},
    .base = {.wheel_radius = 0.08,
             .track = 0.40,
             .max_speed = 0.5,
             .max_accel = 0.5,
             .max_yaw_rate = 1.5,
             .radius = 0.30},
    .memory = {.arenas = {{"console", 64 * 1024},
                          {"frames", 8u << 20},
                          {"modeling", 64u << 20},
                          {"planning", 16u << 20},
                          {"job", 1u << 20},
                          {"telemetry", 64 * 1024}},
               .arena_count = 6},
    .time = {.control_rate_hz = 200, .job_slice_us = 3000},
    .voxel_size = 0.005,
    // The hand 2 mm further off the model on its way in than the contacts need (README, the
    // mission: the jaws opened as far as checked). Measured: the pads' true stops within 0.75 mm
    // of the model's contacts per side on the default box (24 seeds) and six YCB missions, 2.5 mm
    // out on the potted meat's lid rim (not modelled); rendered models 0.9-3.6 mm off at p90.
    .approach_margin = 0.002,
    .arm_home = {0.0, -0.6, -0.9, 0.0, 1.5, 0.0},
    // The emulated joints and odometry report the true chain to well under a millimetre, and
    // the mission's one-sided arc leaves the refinement a gauge it drifts along: measured on
    // the default scene, refined models sat 5-12 mm off the true box, given poses 0.1 mm.
    .refine_camera_poses = false,
    // CiA 301 heartbeats every 100 ms; three missed is a silent node (the consumer time). The
    // drives are CiA 402 drives in cyclic synchronous position mode, SYNC every 10 ms on each of
    // the two buses (README: 200 Hz would load the arm's 500 kbit/s bus past half on its own;
    // the three base drives and a console over CAN on one bus with the arm would overload it).
    .can_nodes = {.nodes = {{1, "joint1", 0, kJointCountsPerRad},
                            {2, "joint2", 1, kJointCountsPerRad},
                            {3, "joint3", 2, kJointCountsPerRad},
                            {4, "joint4", 3, kJointCountsPerRad},
                            {5, "joint5", 4, kJointCountsPerRad},
                            {6, "joint6", 5, kJointCountsPerRad},
                            // The base's bus (README "Bus plan"): the gripper and both wheels.
                            {.id = 7, .name = "gripper", .counts_per_unit = kGripperCountsPerM, .gripper = true, .bus = 1},
                            {.id = 8, .name = "wheel_left", .counts_per_unit = kWheelCountsPerRad, .wheel = 0, .bus = 1},
                            {.id = 9, .name = "wheel_right", .counts_per_unit = kWheelCountsPerRad, .wheel = 1, .bus = 1}},
                  .count = 9,
                  .heartbeat_ms = 100,
                  .timeout_ms = 350,
                  .sync_period_ms = 10},
};

}  // namespace magpie::emu
