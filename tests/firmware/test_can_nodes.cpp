// The emulator's drives on its CAN bus: the firmware starts them (NMT), hears their
// heartbeats, and a drive that falls silent stops the robot, named, until it is heard again.
#include <catch2/catch.hpp>

#include "tests/firmware/fixture.hpp"

using namespace magpie;
using magpie::test::Booted;
using magpie::test::final_line;

TEST_CASE("can nodes: every emulated drive is started and heard, and a silent one stops the robot by name") {
  Booted b(1, "test-tmp/can-nodes");
  std::string why;
  REQUIRE(b.boot(why));
  b.send("wait 1");
  const std::string all = b.send("can");
  CHECK(final_line(all) == "ok can nodes=9 silent=0 console=none");
  CHECK(all.find("node 5 joint5 state=operational heard=1 silent=0") != std::string::npos);
  CHECK(all.find("node 9 wheel_right state=operational") != std::string::npos);
  CHECK(b.board.can_drives_of(7).state_of(7) == hal::canopen::NmtState::operational);

  CHECK(final_line(b.send("fault inject can_silent 5")).rfind("ok", 0) == 0);
  const std::string during = b.send("wait 0.5");
  CHECK(during.find("# alarm CAN node 5 (joint5) silent: no heartbeat for 350 ms") != std::string::npos);
  CHECK(final_line(b.send("status")).find("state=estop") != std::string::npos);
  CHECK(final_line(b.send("arm home")).rfind("error:6", 0) == 0);
  CHECK(final_line(b.send("resume")) == "error:11 CAN node 5 (joint5) silent: resume refused");
  const std::string nodes = b.send("can");
  CHECK(final_line(nodes) == "ok can nodes=9 silent=1 console=none");
  CHECK(nodes.find("node 5 joint5 state=operational heard=1 silent=1") != std::string::npos);

  CHECK(final_line(b.send("fault clear")).rfind("ok", 0) == 0);
  const std::string back = b.send("wait 0.3");
  CHECK(back.find("# event can node 5 (joint5) heard again state=operational") != std::string::npos);
  CHECK(final_line(b.send("resume")) == "ok resume");
  CHECK(final_line(b.send("arm home")).rfind("ok arm", 0) == 0);
  CHECK(b.send("can").find("silences=1") != std::string::npos);
}
