// Where tests find the shared real data (../shared/data beside the project, or $MAGPIE_DATA).
#pragma once
#include <string>

namespace magpie::test {

std::string data_dir();                        // no trailing slash
std::string data_path(const std::string& rel); // data_dir() + "/" + rel
bool data_exists(const std::string& rel);
std::string temp_dir(const std::string& name); // fresh empty folder under the build tree

}  // namespace magpie::test

// A test that needs shared data it cannot find says so, with the path, and stops.
#define MAGPIE_REQUIRE_DATA(rel)                                                   \
  do {                                                                             \
    if (!::magpie::test::data_exists(rel)) {                                       \
      WARN("SKIPPED: test data not found at " << ::magpie::test::data_path(rel));  \
      return;                                                                      \
    }                                                                              \
  } while (0)
