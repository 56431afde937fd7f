#include <cstdio>

#include "firmware/cli.hpp"

namespace magpie::cli {

int model_main(int, char**) {
  std::fprintf(stderr, "error:18 'magpie model' is not built into this version yet\n");
  return 2;
}

}  // namespace magpie::cli
