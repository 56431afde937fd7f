// Options of `magpie run`, parsed once in main so the board can be built from them.
#pragma once
#include <cstdint>
#include <string>

#include "algo/core/result.hpp"

namespace magpie::cli {

struct RunOptions {
  std::string board = "emulator";
  std::string console = "stdio";  // stdio | pty
  std::string script;              // feed console lines from this file, then exit
  std::string out = "magpie-out";  // storage root and outputs
  std::string scene;               // scene file for the emulator (empty: built-in default)
  bool realtime = false;           // pace simulated time to the wall clock
  // Emulator: what task times and job slices are measured with. "counted" (each reading a
  // fixed step) makes a run reproducible on any host; "wall" measures the host's real time;
  // "thread" the firmware thread's CPU time (its own compute on a shared host).
  std::string stopwatch = "counted";
  // How the arm's motion reaches it: `can` (CiA 402 drives on the drive bus, cyclic
  // synchronous position) or `hal` (the board's arm device directly).
  std::string arm = "hal";
  // The same for the gripper (its jaws' drive) and the wheels (theirs), on the base's drive bus;
  // `--drives can|hal` sets all three.
  std::string gripper = "hal";
  std::string wheels = "hal";
  std::uint64_t seed = 1;
  double duration_s = 0;           // stop after this much board time (0: no limit)
};

Result<RunOptions> parse_run_options(int argc, char** argv);
const char* run_usage();

}  // namespace magpie::cli
