#include <catch2/catch.hpp>

#include <random>
#include <regex>
#include <sstream>

#include "tests/firmware/fixture.hpp"

using namespace magpie;
using magpie::test::Booted;
using magpie::test::final_line;

namespace {
Booted& booted() {
  static Booted b;  // one firmware per test binary run is enough for these read-mostly checks
  static bool ok = [] {
    std::string why;
    return b.boot(why);
  }();
  REQUIRE(ok);
  return b;
}
}  // namespace

TEST_CASE("console: banner, version, seq echo and numbered errors") {
  Booted b;
  std::string why;
  REQUIRE(b.boot(why));
  const std::string banner = b.port.take_output();
  CHECK(banner.rfind("# magpie ", 0) == 0);
  CHECK(final_line(b.send("version")).rfind("ok magpie ", 0) == 0);
  CHECK(final_line(b.send("[17] version")).rfind("[17] ok magpie", 0) == 0);
  CHECK(final_line(b.send("[3] frobnicate 1 2")) == "[3] error:2 unknown command 'frobnicate' (try help)");
  CHECK(final_line(b.send("[x] version")).rfind("error:1 ", 0) == 0);
  CHECK(final_line(b.send("arm 1 2 3")).rfind("error:3 usage: ", 0) == 0);
  CHECK(final_line(b.send("arm 0 0 0 0 0 nan")).rfind("error:3 J6", 0) == 0);
  CHECK(final_line(b.send("arm 0 0 0 0 0 9")).rfind("error:4 ", 0) == 0);
  CHECK(final_line(b.send("")) == "ok");
}

TEST_CASE("console: help lists every registered command with its help text") {
  Booted& b = booted();
  const std::string out = b.send("help");
  for (const char* verb : {"help", "version", "status", "tasks", "mem", "time", "estop", "resume", "arm", "gripper",
                           "base", "reset", "fault", "world", "camera"}) {
    INFO(verb);
    CHECK(out.find(std::string("\n") + verb) != std::string::npos);
  }
  CHECK(final_line(out).rfind("ok help ", 0) == 0);
}

TEST_CASE("console: tasks and mem print versioned tables") {
  Booted& b = booted();
  const std::string t = b.send("tasks");
  CHECK(t.find("tasks v1 name rate_hz budget_us prio runs overruns slips max_us mean_us") != std::string::npos);
  CHECK(t.find("task servo 200 100 1 ") != std::string::npos);
  const std::string m = b.send("mem");
  CHECK(m.find("pool planning 0 0 16777216") != std::string::npos);
  CHECK(final_line(m).find("frozen=1") != std::string::npos);
}

TEST_CASE("console: real-time bytes stop, report and resume, even inside a line") {
  Booted b;
  std::string why;
  REQUIRE(b.boot(why));
  b.port.take_output();
  b.port.push("!");
  b.fw.tick();
  b.fw.tick();
  std::string out = b.port.take_output();
  CHECK(out.find("# alarm estop (console)") != std::string::npos);
  CHECK(b.fw.estopped());
  CHECK(final_line(b.send("arm home")).rfind("error:6 ", 0) == 0);
  CHECK(final_line(b.send("base 0.1 0")).rfind("error:6 ", 0) == 0);
  b.port.push("?");
  b.fw.tick();
  b.fw.tick();
  out = b.port.take_output();
  const std::regex status(R"(# status t=[0-9.]+ state=estop base=[-0-9.]+,[-0-9.]+,[-0-9.]+ arm=\w+ grip=[0-9.]+,[01] job=\w+\n)");
  CHECK(std::regex_search(out, status));
  // '~' in the middle of a line acts at once and is removed from the line.
  CHECK(final_line(b.send("ver~sion")).rfind("ok magpie", 0) == 0);
  CHECK_FALSE(b.fw.estopped());
  CHECK(final_line(b.send("arm home")).rfind("ok arm", 0) == 0);
}

TEST_CASE("console: wait holds the reply until motion ends, in simulated time") {
  Booted b;
  std::string why;
  REQUIRE(b.boot(why));
  REQUIRE(final_line(b.send("arm 1.0 -0.6 -0.9 0 1.5 0")).rfind("ok", 0) == 0);
  const std::string out = b.send("wait arm");
  REQUIRE(final_line(out).rfind("ok wait done t=", 0) == 0);
  const auto q = b.board.arm().state().q;
  CHECK(q[0] == Approx(1.0).margin(1e-6));
  CHECK(final_line(b.send("wait 0.5")).rfind("ok wait done", 0) == 0);
  CHECK(final_line(b.send("wait soon")).rfind("error:3 ", 0) == 0);
}

namespace {

// Everything a rejected line must leave untouched.
struct Snapshot {
  JointVector arm_target;
  double grip_target;
  bool estop;
  double base_v, base_w;
  bool operator==(const Snapshot&) const = default;
};

Snapshot snap(Booted& b) {
  Snapshot s;
  s.arm_target = b.board.arm().state().target;
  s.grip_target = b.board.gripper().state().target_width;
  s.estop = b.fw.estopped();
  s.base_v = b.board.wheels().odometry().v;
  s.base_w = b.board.wheels().odometry().w;
  return s;
}

std::string random_line(std::mt19937& rng) {
  static const char* verbs[] = {"arm", "gripper", "base", "status", "tasks", "mem", "time", "version", "fault",
                                "world", "help", "telem", "job", "xyzzy", "ARM", "arm;", "reset"};
  static const char* words[] = {"1", "-0.5", "1e308", "1e999", "nan", "inf", "0x10", "--", "home", "open", "close",
                                "width", "40", "200", "stop", "inject", "list", "camera_drop", "", "0.1", "[", "]"};
  std::uniform_int_distribution<int> kind(0, 9);
  std::string line;
  switch (kind(rng)) {
    case 0: {  // binary bytes, never line ends or real-time bytes (those are not lines)
      std::uniform_int_distribution<int> len(1, 80), byte(0, 255);
      for (int i = len(rng); i > 0; --i) {
        char c = static_cast<char>(byte(rng));
        if (c == '\n' || c == '\r' || c == '!' || c == '?' || c == '~') c = '\x01';
        line.push_back(c);
      }
      break;
    }
    case 1: {  // overlong
      std::uniform_int_distribution<int> len(257, 2000);
      line.assign(static_cast<std::size_t>(len(rng)), 'a');
      break;
    }
    case 2:
      line = "[" + std::to_string(rng() % 1000) + "x] status";
      break;
    default: {  // a verb with random words
      line = verbs[rng() % (sizeof verbs / sizeof *verbs)];
      const int n = static_cast<int>(rng() % 8);
      for (int i = 0; i < n; ++i) line += std::string(" ") + words[rng() % (sizeof words / sizeof *words)];
      if (rng() % 5 == 0) line = "[" + std::to_string(rng() % 100000) + "] " + line;
    }
  }
  return line;
}

}  // namespace

TEST_CASE("console: 100000 random and malformed lines each get exactly one final reply, rejects change nothing") {
  Booted b;
  std::string why;
  REQUIRE(b.boot(why));
  b.port.take_output();
  std::mt19937 rng(20261214);
  const std::regex final_re(R"(^(\[\d+\] )?(ok( .*)?|error:\d+ .+)$)");
  int rejected = 0, accepted = 0, state_violations = 0, reply_violations = 0;
  for (int i = 0; i < 100000; ++i) {
    const std::string line = random_line(rng);
    const Snapshot before = snap(b);
    const auto c0 = b.console->counters();
    b.port.push(line);
    b.port.push("\n");
    // poll() does bounded work (one 512-byte chunk): long lines take several polls.
    for (int k = 0; k < 20 && b.console->counters().lines == c0.lines; ++k) b.console->poll();
    const auto c1 = b.console->counters();
    const std::string out = b.port.take_output();
    int finals = 0;
    std::istringstream lines(out);
    bool error = false;
    for (std::string l; std::getline(lines, l);) {
      if (std::regex_match(l, final_re)) {
        ++finals;
        error = l.find("error:") != std::string::npos && l.rfind("ok", 0) != 0 && l.find("] ok") == std::string::npos;
      }
    }
    if (finals != 1 || (c1.ok + c1.errors) - (c0.ok + c0.errors) != 1) {
      if (reply_violations < 3) WARN("line: " << line << "\nreply: " << out);
      ++reply_violations;
    }
    if (error) {
      ++rejected;
      if (!(snap(b) == before)) {
        if (state_violations < 3) WARN("state changed by rejected line: " << line << "\nreply: " << out);
        ++state_violations;
      }
    } else {
      ++accepted;
      // Accepted commands may move things: let them, then stop everything for the next line.
      b.fw.tick();
      b.port.take_output();
    }
  }
  CHECK(reply_violations == 0);
  CHECK(state_violations == 0);
  CHECK(rejected > 50000);
  CHECK(accepted > 1000);
}

TEST_CASE("console: the checksum job runs in the background and its CRC matches a direct computation") {
  Booted b;
  std::string why;
  REQUIRE(b.boot(why));
  REQUIRE(final_line(b.send("job checksum 300")).rfind("ok job started=checksum bytes=307200", 0) == 0);
  REQUIRE(final_line(b.send("wait job")).rfind("ok wait done", 0) == 0);
  std::vector<std::uint8_t> data(300 * 1024);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = fw::ChecksumJob::pattern_byte(i);
  const std::uint32_t want = ~fw::crc32_update(0xffffffffu, data.data(), data.size());
  CHECK(b.fw.checksum_job().crc() == want);
  CHECK(fw::crc32_update(0xffffffffu, reinterpret_cast<const std::uint8_t*>("123456789"), 9) == ~0xcbf43926u);
}
