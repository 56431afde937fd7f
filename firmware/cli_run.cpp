// `magpie run`: the firmware's main loop on a board, driven from stdio, a pty or a script.
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "firmware/can_console.hpp"
#include "firmware/cli.hpp"
#include "firmware/firmware.hpp"
#include "hal/drivers/fd_serial.hpp"
#include "hal/drivers/memory_serial.hpp"
#include "hal/drivers/slcan.hpp"
#include "hal/drivers/socketcan.hpp"

namespace magpie::cli {
namespace {

// SIGINT/SIGTERM arrive through a signalfd polled by the loop: no global flag needed.
class StopSignals {
 public:
  StopSignals() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    if (sigprocmask(SIG_BLOCK, &set, nullptr) == 0) fd_ = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  }
  ~StopSignals() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool raised() const {
    signalfd_siginfo info;
    return fd_ >= 0 && ::read(fd_, &info, sizeof info) == static_cast<ssize_t>(sizeof info);
  }

 private:
  int fd_ = -1;
};

int report_error(const Error& e) {
  std::fprintf(stderr, "error:%d %s\n", static_cast<int>(e.code), e.text);
  return 1;
}

// The console over CAN on `bus`: the firmware runs the bus, the console reads the port.
Result<fw::Console*> attach_can_console(fw::Firmware& fw, hal::CanBus& bus, const char* transport,
                                        std::optional<fw::CanConsolePort>& port) {
  MAGPIE_TRY(fw.attach_can(bus, transport));
  port.emplace(bus, fw::CanConsoleIds{});
  MAGPIE_TRY(port->start());
  return fw.attach_console(*port);
}

void flush_to_stdout(hal::MemorySerial& port) {
  const std::string out = port.take_output();
  if (!out.empty()) {
    std::fwrite(out.data(), 1, out.size(), stdout);
    std::fflush(stdout);
  }
}

// Feeds the script a line at a time; the next line goes in only once the previous one has
// its final reply. Lines starting with '#' and blank lines are comments.
int run_script(fw::Firmware& fw, hal::MemorySerial& port, fw::Console& console, const RunOptions& opt,
               const StopSignals& stop) {
  std::ifstream in(opt.script);
  if (!in) {
    std::fprintf(stderr, "error:%d cannot open script '%s'\n", static_cast<int>(Err::not_found), opt.script.c_str());
    return 1;
  }
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    lines.push_back(line);
  }
  int failures = 0;
  const std::uint64_t limit_us = opt.duration_s > 0 ? static_cast<std::uint64_t>(opt.duration_s * 1e6) : 0;
  for (const std::string& line : lines) {
    const auto before = console.counters();
    port.push(line);
    port.push("\n");
    for (;;) {
      fw.tick();
      flush_to_stdout(port);
      const auto now = console.counters();
      if (now.ok + now.errors > before.ok + before.errors) {
        failures += static_cast<int>(now.errors - before.errors);
        break;
      }
      if (stop.raised() || (limit_us && fw.board().clock().now_us() >= limit_us)) {
        std::fprintf(stderr, "script stopped before '%s' was answered\n", line.c_str());
        return 1;
      }
    }
  }
  // Let the loop settle one console period so trailing events are printed.
  for (int i = 0; i < 4; ++i) fw.tick();
  flush_to_stdout(port);
  return failures == 0 ? 0 : 1;
}

}  // namespace

int run_main(hal::Board& board, const RunOptions& opt, std::span<const fw::CommandGroup> board_commands) {
  StopSignals stop;
  static_assert(sizeof(fw::Firmware) < (1u << 20), "firmware state stays small");
  auto fw = std::make_unique<fw::Firmware>(board);  // once, at init
  if (Status s = fw->init(); !s) {
    std::fprintf(stderr, "init failed: error:%d %s\n", static_cast<int>(s.code()), s.message());
    return 1;
  }
  for (const fw::CommandGroup& g : board_commands) {
    if (Status s = fw->add_commands(g); !s) {
      std::fprintf(stderr, "init failed: error:%d %s\n", static_cast<int>(s.code()), s.message());
      return 1;
    }
  }
  hal::MemorySerial script_port;
  hal::FdSerial stdio_port(STDIN_FILENO, STDOUT_FILENO);
  hal::PtySerial pty;
  std::optional<hal::SlcanBus> slcan;
  std::optional<hal::SocketCanBus> socketcan;
  std::optional<fw::CanConsolePort> can_port;
  fw::Console* console = nullptr;
  if (!opt.script.empty()) {
    auto c = fw->attach_console(script_port);
    if (!c) return 1;
    console = *c;
  } else if (opt.console == "pty") {
    auto p = hal::PtySerial::open_new(&pty);
    if (!p) return report_error(p.error());
    std::printf("# console pty %s\n", pty.slave_path());
    std::fflush(stdout);
    auto c = fw->attach_console(pty);
    if (!c) return 1;
    console = *c;
  } else if (opt.console == "slcan") {
    // The robot plays a USB-CAN adapter on a pty: a host's SLCAN tool joins its bus there.
    auto p = hal::PtySerial::open_new(&pty);
    if (!p) return report_error(p.error());
    slcan.emplace(pty, hal::SlcanRole::adapter);
    auto c = attach_can_console(*fw, *slcan, "slcan", can_port);
    if (!c) return report_error(c.error());
    console = *c;
    std::printf("# console slcan %s\n", pty.slave_path());
    std::fflush(stdout);
  } else if (opt.console.rfind("socketcan:", 0) == 0) {
    socketcan.emplace();
    if (Status s = socketcan->open(opt.console.c_str() + 10); !s) return report_error(s.error());
    auto c = attach_can_console(*fw, *socketcan, "socketcan", can_port);
    if (!c) return report_error(c.error());
    console = *c;
    std::printf("# console socketcan %s\n", opt.console.c_str() + 10);
    std::fflush(stdout);
  } else {
    auto c = fw->attach_console(stdio_port);
    if (!c) return 1;
    console = *c;
  }
  fw->freeze();
  if (!opt.script.empty()) return run_script(*fw, script_port, *console, opt, stop);

  const std::uint64_t limit_us = opt.duration_s > 0 ? static_cast<std::uint64_t>(opt.duration_s * 1e6) : 0;
  for (;;) {
    fw->tick();
    if ((fw->scheduler().ticks() & 63) == 0 && stop.raised()) break;
    if (limit_us && board.clock().now_us() >= limit_us) break;
    if (opt.console == "stdio" && fw->consoles_at_eof()) break;
  }
  return 0;
}

}  // namespace magpie::cli
