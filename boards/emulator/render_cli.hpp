#pragma once

namespace magpie::emu {

// magpie render --object OBJ|--scene FILE --views N [--radius M] [--elevation DEG]
//               [--background black|scene] [--seed S] --out DIR
int render_main(int argc, char** argv);

}  // namespace magpie::emu
