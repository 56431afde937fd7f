// The board description handed to firmware code that must not include boards/ (the `plan` CLI).
#include "boards/emulator/board_desc.hpp"

#include "firmware/cli.hpp"

namespace magpie::cli {

const hal::BoardDesc& default_board_desc() { return emu::kEmulatorBoard; }

}  // namespace magpie::cli
