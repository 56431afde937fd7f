// The emulator's own console commands (faults, world, camera snapshot), registered beside the
// firmware's core table.
#pragma once
#include "boards/emulator/emulator_board.hpp"
#include "firmware/command.hpp"
#include "firmware/run_options.hpp"

namespace magpie::emu {

class EmulatorConsole {
 public:
  explicit EmulatorConsole(EmulatorBoard& board) : board_(board) {}
  Status init(const cli::RunOptions& opt);
  fw::CommandGroup commands();
  EmulatorBoard& board() { return board_; }

 private:
  EmulatorBoard& board_;
};

}  // namespace magpie::emu
