// SocketCAN is built everywhere; where the kernel has AF_CAN and a vcan0, frames go round.
#include <catch2/catch.hpp>

#include <string>

#include "hal/drivers/socketcan.hpp"

using namespace magpie;

TEST_CASE("socketcan: opens vcan0 and loops a frame, or says plainly why it cannot") {
  hal::SocketCanBus a;
  CHECK(a.open("an-interface-name-too-long").code() == Err::bad_argument);
  Status s = a.open("vcan0");
  if (!s) {
    const std::string why = s.message();
    // The two honest reasons on a machine without a CAN bus.
    const bool no_af_can = s.code() == Err::hardware && why.find("no AF_CAN") != std::string::npos;
    const bool no_iface = s.code() == Err::not_found && why.find("vcan0") != std::string::npos;
    CHECK((no_af_can || no_iface));
    WARN("SKIPPED the vcan0 loop: " << why);
    CHECK_FALSE(a.is_open());
    CHECK(a.send(hal::CanFrame{}).code() == Err::io);
    return;
  }
  hal::SocketCanBus b;
  REQUIRE(b.open("vcan0").ok());
  int got = 0;
  auto on = [](void* ctx, const hal::CanFrame& f) {
    if (f.id == 0x7E8 && f.dlc == 2 && f.data[0] == 0x6F) ++*static_cast<int*>(ctx);
  };
  REQUIRE(b.subscribe(0x7E8, 0x7FF, on, &got).ok());
  hal::CanFrame f;
  f.id = 0x7E8;
  f.dlc = 2;
  f.data[0] = 0x6F;
  f.data[1] = 0x6B;
  REQUIRE(a.send(f).ok());
  a.run(4, 0);
  for (int i = 0; i < 100 && got == 0; ++i) b.run(0, 4);
  CHECK(got == 1);
}
