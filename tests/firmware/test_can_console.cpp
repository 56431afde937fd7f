// The console over CAN, end to end in-process: a host's SLCAN lines in, the firmware's
// console answering in frames on its own id, through the adapter-role SLCAN bus.
#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <string>

#include "boards/emulator/emulator_board.hpp"
#include "firmware/can_console.hpp"
#include "firmware/firmware.hpp"
#include "hal/drivers/memory_serial.hpp"
#include "hal/drivers/slcan.hpp"

using namespace magpie;

namespace {

// What a host tool does: send console bytes as frames, read the robot's frames back.
struct CanHost {
  hal::MemorySerial link;  // the SLCAN line between host and robot
  std::string received;    // console bytes from the robot, in order
  std::string other;       // SLCAN lines that were not the console's frames

  void send_bytes(const std::string& bytes, std::uint32_t id = 0x7E0) {
    for (std::size_t i = 0; i < bytes.size(); i += 8) {
      hal::CanFrame f;
      f.id = id;
      for (std::size_t k = i; k < bytes.size() && k < i + 8; ++k) f.data[f.dlc++] = static_cast<std::uint8_t>(bytes[k]);
      char line[hal::slcan::kMaxFrameLine];
      link.push(std::string(line, hal::slcan::encode(f, line)));
    }
  }
  void join() { link.push("t7E00\r"); }
  // Splits what the robot wrote into SLCAN lines; keeps the console's bytes.
  void collect() {
    std::string out = link.take_output();
    std::size_t at = 0;
    while (at < out.size()) {
      std::size_t end = out.find_first_of("\r\a", at);
      if (end == std::string::npos) end = out.size();
      const std::string line = out.substr(at, end - at);
      at = end + 1;
      auto f = hal::slcan::decode(line.data(), line.size());
      if (f && f->id == 0x7E8)
        received.append(reinterpret_cast<const char*>(f->data), f->dlc);
      else
        other += line + "|";
    }
  }
};

struct CanBooted {
  emu::EmulatorBoard board{emu::EmulatorOptions{1, false, "test-tmp/can-console"}};
  fw::Firmware fw{board};
  CanHost host;
  hal::SlcanBus bus{host.link, hal::SlcanRole::adapter};
  fw::CanConsolePort port{bus, fw::CanConsoleIds{}};

  void boot() {
    REQUIRE(fw.init().ok());
    REQUIRE(fw.attach_can(bus, "slcan").ok());
    REQUIRE(port.start().ok());
    REQUIRE(fw.attach_console(port).ok());
    fw.freeze();
  }
  // Ticks until `text` has arrived (or the tick budget is spent).
  bool tick_until(const std::string& text, int max_ticks = 2000) {
    for (int i = 0; i < max_ticks; ++i) {
      fw.tick();
      host.collect();
      if (host.received.find(text) != std::string::npos) return true;
    }
    return false;
  }
};

}  // namespace

TEST_CASE("can console: a host joins through SLCAN, gets the banner and one reply per line") {
  CanBooted r;
  r.boot();
  // Before the host opens the channel nothing reaches it (the first banner is dropped, counted).
  for (int i = 0; i < 4; ++i) r.fw.tick();
  r.host.collect();
  CHECK(r.host.received.empty());
  CHECK(r.bus.counters().tx_dropped > 0);

  r.host.link.push("C\rS6\rO\rO\r");
  r.host.join();
  REQUIRE(r.tick_until("# magpie "));
  r.host.send_bytes("[7] version\nstatus\n");
  REQUIRE(r.tick_until("\nok status"));
  CHECK(r.host.received.find("[7] ok magpie ") != std::string::npos);

  // `help` is longer than the bus's transmit queue: it arrives whole, a few frames per tick.
  r.host.received.clear();
  r.host.send_bytes("[8] help\n");
  REQUIRE(r.tick_until("[8] ok help"));
  CHECK(r.host.received.size() > hal::SlcanBus::kTxQueue * 8);
  for (const char* verb : {"\nversion", "\nstatus", "\ncan", "\nmodel", "\nplan"})
    CHECK(r.host.received.find(verb) != std::string::npos);

  r.host.send_bytes("[9] can\n");
  REQUIRE(r.tick_until("[9] ok can nodes=9 silent=0 console=slcan"));
  CHECK(r.host.received.find("\nbus console transport=slcan tx=") != std::string::npos);
  CHECK(r.bus.counters().errors == 0);
}

TEST_CASE("can console: corrupt frames, other ids and a garbled line leave the console serving") {
  CanBooted r;
  r.boot();
  r.host.link.push("O\r");
  r.host.join();
  REQUIRE(r.tick_until("# magpie "));
  r.host.link.push("t7E03AB\rt7E0Z\r");        // malformed: refused by the adapter
  r.host.send_bytes("status\n", 0x123);        // another node's frame: not the console's
  r.host.send_bytes("[1] frobnicate 1 2\n");   // a console line it does not know
  REQUIRE(r.tick_until("[1] error:2"));
  r.host.send_bytes("[2] time\n");
  REQUIRE(r.tick_until("[2] ok time t_us="));
  CHECK(r.host.received.find("ok status") == std::string::npos);
  CHECK(r.bus.counters().errors == 2);
  // The real-time '?' byte answers at once, before any line.
  r.host.send_bytes("?");
  REQUIRE(r.tick_until("# status "));
}

TEST_CASE("can console: without a console bus `can` says so, and a second bus is refused") {
  CanBooted r;
  REQUIRE(r.fw.init().ok());
  hal::MemorySerial plain;
  REQUIRE(r.fw.attach_console(plain).ok());
  r.fw.freeze();
  plain.push("can\n");
  for (int i = 0; i < 10; ++i) r.fw.tick();
  const std::string out = plain.take_output();
  CHECK(out.find("ok can nodes=9 silent=0 console=none") != std::string::npos);
  CHECK(out.find("bus console") == std::string::npos);
  REQUIRE(r.fw.attach_can(r.bus, "slcan").ok());
  CHECK(r.fw.attach_can(r.bus, "slcan").code() == Err::busy);
}

TEST_CASE("can console: the DBC shipped for host tools names the ids the firmware uses") {
  std::ifstream dbc(std::string(MAGPIE_SOURCE_DIR) + "/tools/can/magpie.dbc");
  REQUIRE(dbc.good());
  std::stringstream ss;
  ss << dbc.rdbuf();
  const std::string text = ss.str();
  const fw::CanConsoleIds ids;
  CHECK(text.find("BO_ " + std::to_string(ids.from_host) + " CONSOLE_FROM_HOST: 8 HOST") != std::string::npos);
  CHECK(text.find("BO_ " + std::to_string(ids.to_host) + " CONSOLE_TO_HOST: 8 ROBOT") != std::string::npos);
}
