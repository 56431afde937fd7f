// SLCAN: the line codec, the adapter role as a host tool drives it, and the host role.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "hal/drivers/memory_serial.hpp"
#include "hal/drivers/slcan.hpp"

using namespace magpie;

namespace {

std::string encoded(const hal::CanFrame& f) {
  char line[hal::slcan::kMaxFrameLine + 1] = {};
  const std::size_t n = hal::slcan::encode(f, line);
  return std::string(line, n);
}

hal::CanFrame frame(std::uint32_t id, std::initializer_list<int> bytes, bool extended = false, bool rtr = false) {
  hal::CanFrame f;
  f.id = id;
  f.extended = extended;
  f.rtr = rtr;
  for (int b : bytes) f.data[f.dlc++] = static_cast<std::uint8_t>(b);
  return f;
}

struct Collected {
  std::vector<hal::CanFrame> frames;
  static void on(void* ctx, const hal::CanFrame& f) { static_cast<Collected*>(ctx)->frames.push_back(f); }
};

}  // namespace

TEST_CASE("slcan codec: frames of every kind encode as Lawicel lines and decode back") {
  CHECK(encoded(frame(0x7E8, {0x41, 0x0A})) == "t7E82410A\r");
  CHECK(encoded(frame(0x1ABCDEF0, {1, 2, 3, 4, 5, 6, 7, 8}, true)) == "T1ABCDEF080102030405060708\r");
  CHECK(encoded(frame(0x123, {}, false, true)) == "r1230\r");
  hal::CanFrame remote = frame(0x10, {}, true, true);
  remote.dlc = 4;  // a remote frame asks for 4 bytes and carries none
  CHECK(encoded(remote) == "R000000104\r");
  CHECK(encoded(frame(0x7E0, {})) == "t7E00\r");

  for (const hal::CanFrame& f : {frame(0x7E8, {0x41, 0x0A}), frame(0x1ABCDEF0, {1, 2, 3, 4, 5, 6, 7, 8}, true),
                                 frame(0x7FF, {0xFF}), frame(0x000, {}), remote}) {
    const std::string line = encoded(f);
    auto back = hal::slcan::decode(line.data(), line.size() - 1);
    REQUIRE(back.ok());
    CHECK(back->id == f.id);
    CHECK(back->dlc == f.dlc);
    CHECK(back->extended == f.extended);
    CHECK(back->rtr == f.rtr);
    if (!f.rtr) CHECK(std::memcmp(back->data, f.data, f.dlc) == 0);
  }
  auto lower = hal::slcan::decode("t7e82ab0a", 9);  // lower-case hex digits, as some tools send
  REQUIRE(lower.ok());
  CHECK(lower->id == 0x7E8);
  CHECK(lower->data[0] == 0xAB);
}

TEST_CASE("slcan codec: malformed frame lines are refused with the reason") {
  const char* bad[] = {
      "",                  // empty
      "x1230",             // not a frame
      "t12",               // too short for an id and dlc
      "t12G1AA",           // bad id digit
      "t1239",             // dlc over 8
      "t1232AA",           // dlc 2, one byte given
      "t1231AAB",          // an extra digit
      "t1231ZZ",           // bad data digits
      "T200000000",        // 29-bit id out of range
      "T1234567",          // too short for an extended id
  };
  for (const char* line : bad) {
    auto r = hal::slcan::decode(line, std::strlen(line));
    INFO(line);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code == Err::corrupt_data);
    CHECK(std::string(r.error().text).rfind("slcan: ", 0) == 0);
  }
}

TEST_CASE("slcan adapter: answers a host tool's start-up (C, S6, O, O, V) and refuses what it cannot do") {
  hal::MemorySerial port;
  hal::SlcanBus bus(port, hal::SlcanRole::adapter);
  REQUIRE(bus.start().ok());
  CHECK_FALSE(bus.channel_open());
  port.push("C\rS6\rO\rO\rV\rN\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\r\r\r\rV1013\rNMGP1\r");
  CHECK(bus.channel_open());
  CHECK(bus.bitrate_code() == 6);
  // The bit rate changes only while the channel is closed; timestamps are not offered.
  port.push("S4\rZ1\rZ0\rQ\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\a\a\r\a");
  CHECK(bus.bitrate_code() == 6);
  CHECK(bus.refused_commands() == 3);
  port.push("C\rS4\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\r\r");
  CHECK(bus.bitrate_code() == 4);
  CHECK_FALSE(bus.channel_open());
}

TEST_CASE("slcan adapter: host frames reach subscribers only while open, and bad lines change nothing") {
  hal::MemorySerial port;
  hal::SlcanBus bus(port, hal::SlcanRole::adapter);
  Collected console, everything;
  REQUIRE(bus.subscribe(0x7E0, 0x7FF, &Collected::on, &console).ok());
  REQUIRE(bus.subscribe(0, 0, &Collected::on, &everything).ok());

  port.push("t7E021234\r");  // before O: the adapter refuses it
  bus.run(8, 8);
  CHECK(port.take_output() == "\a");
  CHECK(console.frames.empty());

  port.push("O\rt7E021234\r\nT000001231AB\rt7E03AB\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\rz\rZ\r\a");
  REQUIRE(console.frames.size() == 1);
  CHECK(console.frames[0].data[0] == 0x12);
  CHECK(console.frames[0].data[1] == 0x34);
  CHECK(everything.frames.size() == 2);
  CHECK(bus.counters().rx == 2);
  CHECK(bus.counters().errors == 1);

  // A line longer than any command is refused whole; the next line works.
  port.push(std::string(100, '7') + "\rt7E011F\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\az\r");
  REQUIRE(console.frames.size() == 2);
  CHECK(console.frames[1].data[0] == 0x1F);

  // Listen-only: frames from the host are refused, the robot's still go out.
  port.push("C\rL\rt7E011F\r");
  REQUIRE(bus.send(frame(0x7E8, {0x6F, 0x6B})).ok());
  bus.run(8, 8);
  CHECK(port.take_output() == "\r\r\at7E826F6B\r");
  CHECK(console.frames.size() == 2);
  CHECK(bus.listen_only());
}

TEST_CASE("slcan adapter: bounded work per run, and a closed channel drops and counts the robot's frames") {
  hal::MemorySerial port;
  hal::SlcanBus bus(port, hal::SlcanRole::adapter);
  Collected got;
  REQUIRE(bus.subscribe(0, 0, &Collected::on, &got).ok());
  std::string lines = "O\r";
  for (int i = 0; i < 20; ++i) lines += "t1001" + std::string(1, "0123456789ABCDEF"[i % 16]) + "0\r";
  port.push(lines);
  bus.run(0, 5);
  CHECK(got.frames.size() == 5);
  bus.run(0, 5);
  CHECK(got.frames.size() == 10);
  bus.run(0, 100);
  CHECK(got.frames.size() == 20);

  for (int i = 0; i < 12; ++i) REQUIRE(bus.send(frame(0x7E8, {i})).ok());
  (void)port.take_output();
  bus.run(4, 0);
  std::string out = port.take_output();
  CHECK(std::count(out.begin(), out.end(), '\r') == 4);
  port.push("C\r");
  bus.run(100, 8);
  CHECK(bus.counters().tx == 4);
  CHECK(bus.counters().tx_dropped == 8);

  // The transmit queue is fixed: past it, send says busy and keeps nothing.
  int accepted = 0;
  while (bus.send(frame(0x7E8, {1})).ok()) ++accepted;
  CHECK(accepted == hal::SlcanBus::kTxQueue);
  auto full = bus.send(frame(0x7E8, {1}));
  CHECK(full.code() == Err::busy);
}

TEST_CASE("slcan host: opens the adapter at start, sends frames, takes received ones, counts refusals") {
  hal::MemorySerial port;
  hal::SlcanBus bus(port, hal::SlcanRole::host);
  Collected got;
  REQUIRE(bus.subscribe(0x181, 0x7FF, &Collected::on, &got).ok());
  CHECK(bus.start(9).code() == Err::out_of_range);
  REQUIRE(bus.start(6).ok());
  CHECK(port.take_output() == "C\rS6\rO\r");
  REQUIRE(bus.send(frame(0x601, {0x40, 0x41, 0x60, 0x00})).ok());
  port.push("\r\r\rz\rt18124142\r\a");
  bus.run(8, 8);
  CHECK(port.take_output() == "t601440416000\r");
  REQUIRE(got.frames.size() == 1);
  CHECK(got.frames[0].dlc == 2);
  CHECK(bus.refused_commands() == 1);
  CHECK(bus.counters().rx == 1);
  CHECK(bus.counters().tx == 1);
}

TEST_CASE("slcan adapter: 200000 random bytes between real frames: every real frame arrives once, the adapter still answers") {
  hal::MemorySerial port(8 << 20);
  hal::SlcanBus bus(port, hal::SlcanRole::adapter);
  Collected got;
  REQUIRE(bus.subscribe(0x7E0, 0x7FF, &Collected::on, &got).ok());
  std::uint64_t state = 0x9E3779B97F4A7C15ull;  // fixed seed: the same bytes every run
  auto next = [&state] {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
  };
  const char alphabet[] = "tTrRSOCLVNFZ0123456789ABCDEFabcdef\r\a\n xyz";
  int sent = 0;
  for (int chunk = 0; chunk < 2000; ++chunk) {
    std::string noise;
    for (int i = 0; i < 100; ++i) noise += alphabet[next() % (sizeof alphabet - 1)];
    // Noise may leave a partial line or close the channel: a CR ends the line, O reopens the
    // channel, then a marker frame carrying its sequence number (noise can form frames too).
    char marker[32];
    std::snprintf(marker, sizeof marker, "\rO\rt7E02%04X\r", chunk);
    port.push(noise + marker);
    ++sent;
    bus.run(8, 64);
  }
  for (int i = 0; i < 100; ++i) bus.run(8, 64);
  // Every marker arrived, in order, once; anything else on 0x7E0 came from the noise itself.
  int next_marker = 0;
  for (const hal::CanFrame& f : got.frames)
    if (f.dlc == 2 && ((f.data[0] << 8) | f.data[1]) == next_marker) ++next_marker;
  CHECK(next_marker == sent);
  (void)port.take_output();
  port.push("\rV\r");
  bus.run(8, 8);
  CHECK(port.take_output() == "\rV1013\r");
}
