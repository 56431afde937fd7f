// Boots the whole firmware in-process on the emulator board and checks the console transcript
// of a fixed session against a golden file. Everything in it is deterministic (simulated
// time, fixed seed). Left out on purpose: timing statistics (`tasks`), background-job
// completion times (they depend on CPU speed) and "# overrun" reports (ditto).
// Regenerate after an intended change: MAGPIE_UPDATE_GOLDEN=1 ./tests/test_scenario
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "tests/firmware/fixture.hpp"
#include "tests/support/test_data.hpp"

namespace {

const char* kSession[] = {
    "version",
    "[1] status",
    "arm",
    "arm home",
    "wait arm",
    "[2] arm 0.4 -0.5 -0.8 0.1 1.3 -0.2",
    "wait arm",
    "arm",
    "arm 0 0 0 0 0 7",
    "arm 0 0 zero 0 0 0",
    "gripper width 40 25",
    "wait gripper",
    "gripper",
    "gripper open",
    "wait gripper",
    "base 0.25 0 2",
    "wait 3",
    "base",
    "estop",
    "arm home",
    "base 0.1 0",
    "resume",
    "[3] frobnicate",
    "base 9 0",
    "time",
    "mem",
    "fault inject camera_drop 2",
    "camera snapshot a.png",
    "camera snapshot b.png",
    "fault clear",
    "world status",
};

std::string golden_path() { return std::string(MAGPIE_SOURCE_DIR) + "/tests/scenario/golden/boot_transcript.txt"; }

}  // namespace

TEST_CASE("boot on the emulator board and replay a console session: transcript matches the golden file") {
  magpie::test::Booted b(7, magpie::test::temp_dir("boot_transcript"));
  std::string why;
  REQUIRE(b.boot(why));
  std::ostringstream transcript;
  transcript << b.port.take_output();
  for (const char* line : kSession) transcript << "> " << line << "\n" << b.send(line);
  std::string got;
  std::istringstream raw(transcript.str());
  for (std::string l; std::getline(raw, l);)
    if (l.rfind("# overrun ", 0) != 0) got += l + "\n";

  if (const char* up = std::getenv("MAGPIE_UPDATE_GOLDEN"); up && std::string(up) == "1") {
    std::ofstream(golden_path()) << got;
    WARN("golden transcript rewritten: " << golden_path());
  }
  std::ifstream in(golden_path());
  REQUIRE(in.good());
  std::stringstream want;
  want << in.rdbuf();
  // Compare line by line so a failure points at the first difference.
  std::istringstream g(got), w(want.str());
  std::string gl, wl;
  int n = 0;
  while (true) {
    const bool more_g = static_cast<bool>(std::getline(g, gl));
    const bool more_w = static_cast<bool>(std::getline(w, wl));
    ++n;
    if (!more_g && !more_w) break;
    INFO("transcript line " << n);
    REQUIRE(more_g == more_w);
    REQUIRE(gl == wl);
  }
}
