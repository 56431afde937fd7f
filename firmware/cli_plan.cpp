#include <cstdio>

#include "firmware/cli.hpp"

namespace magpie::cli {

int plan_main(int, char**) {
  std::fprintf(stderr, "error:18 'magpie plan' is not built into this version yet\n");
  return 2;
}

}  // namespace magpie::cli
