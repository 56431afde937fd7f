#include "boards/emulator/render_cli.hpp"

#include <cstdio>

namespace magpie::emu {

int render_main(int, char**) {
  std::fprintf(stderr, "error:18 'magpie render' is not built into this version yet\n");
  return 2;
}

}  // namespace magpie::emu
