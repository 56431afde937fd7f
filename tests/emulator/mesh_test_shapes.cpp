#include "tests/emulator/mesh_test_shapes.hpp"

#include <fstream>

namespace magpie::test {

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

}  // namespace magpie::test
