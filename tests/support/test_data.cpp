#include "tests/support/test_data.hpp"

#include <cstdlib>
#include <filesystem>

namespace magpie::test {

std::string data_dir() {
  if (const char* env = std::getenv("MAGPIE_DATA"); env && *env) return env;
  return std::string(MAGPIE_SOURCE_DIR) + "/../shared/data";
}

std::string data_path(const std::string& rel) { return data_dir() + "/" + rel; }

bool data_exists(const std::string& rel) { return std::filesystem::exists(data_path(rel)); }

std::string temp_dir(const std::string& name) {
  namespace fs = std::filesystem;
  fs::path p = fs::current_path() / "test-tmp" / name;
  std::error_code ec;
  fs::remove_all(p, ec);
  fs::create_directories(p, ec);
  return p.string();
}

}  // namespace magpie::test
