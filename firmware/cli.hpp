// Subcommands of the one `magpie` binary. Each returns the process exit status.
#pragma once
#include <span>

#include "firmware/command.hpp"
#include "firmware/run_options.hpp"

namespace magpie::hal {
class Board;
struct BoardDesc;
}  // namespace magpie::hal

namespace magpie::cli {

// magpie run ...: boots the firmware on the board that boards/<board>/main.cpp built, with the
// board's own console commands, and runs the loop until the script ends, stdin closes, the
// duration passes or SIGINT/SIGTERM arrives.
int run_main(hal::Board& board, const RunOptions& opt, std::span<const fw::CommandGroup> board_commands);

// magpie plan --model model.ply ... --out grasps.json   (firmware/cli_plan.cpp); the board's
// description (arm, gripper, voxel size) comes from main, so firmware/ never includes boards/.
int plan_main(const hal::BoardDesc& board, int argc, char** argv);

// magpie model --images DIR --par FILE ... --out DIR      (firmware/cli_model.cpp)
int model_main(int argc, char** argv);

}  // namespace magpie::cli
