// Foundation benchmarks: scheduler overhead per tick (10 tasks) and the console round trip
// for `status` over a pty, the way a serial client sees it. Prints measured medians.
#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/emulator_commands.hpp"
#include "firmware/firmware.hpp"
#include "hal/drivers/fd_serial.hpp"

using namespace magpie;

namespace {

std::uint64_t wall_us() {
  using namespace std::chrono;
  return static_cast<std::uint64_t>(duration_cast<microseconds>(steady_clock::now().time_since_epoch()).count());
}
double wall_ns() {
  using namespace std::chrono;
  return static_cast<double>(duration_cast<nanoseconds>(steady_clock::now().time_since_epoch()).count());
}

// Board time jumps to each tick at once; the stopwatch is the real one.
class InstantClock : public hal::Clock {
 public:
  std::uint64_t now_us() const override { return now_; }
  void sleep_until_us(std::uint64_t t) override { now_ = t; }
  std::uint64_t stopwatch_us() const override { return wall_us(); }

 private:
  std::uint64_t now_ = 0;
};

void noop(void* ctx) { ++*static_cast<std::uint64_t*>(ctx); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double scheduler_overhead_us() {
  static const fw::TaskSpec table[] = {
      {"t0", 200, 10, 0, &noop}, {"t1", 200, 10, 1, &noop}, {"t2", 200, 10, 2, &noop}, {"t3", 100, 10, 3, &noop},
      {"t4", 100, 10, 4, &noop}, {"t5", 100, 10, 5, &noop}, {"t6", 50, 10, 6, &noop},  {"t7", 50, 10, 7, &noop},
      {"t8", 10, 10, 8, &noop},  {"t9", 1, 10, 9, &noop},
  };
  std::vector<double> per_tick;
  for (int rep = 0; rep < 7; ++rep) {
    InstantClock clock;
    std::uint64_t count = 0;
    fw::Scheduler s;
    if (!s.init(table, 200, 1000, clock, &count).ok()) return -1;
    constexpr int kTicks = 200000;
    const double t0 = wall_ns();
    for (int i = 0; i < kTicks; ++i) s.tick();
    per_tick.push_back((wall_ns() - t0) / kTicks / 1000.0);
  }
  return median(per_tick);
}

struct PtyRoundTrip {
  double median_us = -1, p99_us = -1;
  int samples = 0;
};

PtyRoundTrip pty_round_trip() {
  PtyRoundTrip r;
  emu::EmulatorBoard board(emu::EmulatorOptions{1, false, "magpie-bench-data", emu::Stopwatch::wall});
  emu::EmulatorConsole emu_console(board);
  fw::Firmware fw(board);
  hal::PtySerial pty;
  if (!fw.init().ok() || !fw.add_commands(emu_console.commands()).ok() || !hal::PtySerial::open_new(&pty).ok() ||
      !fw.attach_console(pty).ok())
    return r;
  fw.freeze();
  std::atomic<bool> stop{false};
  std::thread loop([&] {
    while (!stop.load(std::memory_order_relaxed)) fw.tick();
  });
  const int fd = ::open(pty.slave_path(), O_RDWR | O_NOCTTY);
  std::vector<double> rt;
  if (fd >= 0) {
    termios t;
    tcgetattr(fd, &t);
    cfmakeraw(&t);
    tcsetattr(fd, TCSANOW, &t);
    std::string acc;
    char buf[4096];
    auto read_until = [&](const char* needle, int timeout_ms) {
      const std::uint64_t end = wall_us() + static_cast<std::uint64_t>(timeout_ms) * 1000;
      while (acc.find(needle) == std::string::npos && wall_us() < end) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 10) > 0) {
          const ssize_t n = ::read(fd, buf, sizeof buf);
          if (n > 0) acc.append(buf, static_cast<std::size_t>(n));
        }
      }
      return acc.find(needle) != std::string::npos;
    };
    read_until("\n", 1000);  // banner
    for (int i = 0; i < 1000; ++i) {
      acc.clear();
      char line[32];
      const int n = std::snprintf(line, sizeof line, "[%d] status\n", i);
      char want[32];
      std::snprintf(want, sizeof want, "[%d] ok status", i);
      const double t0 = wall_ns();
      if (::write(fd, line, static_cast<std::size_t>(n)) != n) break;
      if (!read_until(want, 1000)) break;
      read_until("\n", 1000);
      rt.push_back((wall_ns() - t0) / 1000.0);
    }
    ::close(fd);
  }
  stop = true;
  loop.join();
  if (!rt.empty()) {
    std::sort(rt.begin(), rt.end());
    r.median_us = rt[rt.size() / 2];
    r.p99_us = rt[rt.size() * 99 / 100];
    r.samples = static_cast<int>(rt.size());
  }
  return r;
}

}  // namespace

int main() {
  std::printf("bench_firmware (simulated time: --fast; single loop thread)\n");
  std::printf("%-44s %12s %12s %8s\n", "measure", "measured", "target", "verdict");
  const double sched = scheduler_overhead_us();
  std::printf("%-44s %9.3f us %9s us %8s\n", "scheduler overhead per tick, 10 tasks", sched, "<= 5", sched <= 5 ? "met" : "MISSED");
  const PtyRoundTrip pty = pty_round_trip();
  std::printf("%-44s %9.1f us %9s us %8s\n", "console 'status' round trip over pty (median)", pty.median_us, "<= 1000",
              (pty.median_us > 0 && pty.median_us <= 1000) ? "met" : "MISSED");
  std::printf("%-44s %9.1f us %12s %8s\n", "console 'status' round trip over pty (p99)", pty.p99_us, "-", "-");
  std::printf("pty samples: %d\n", pty.samples);
  return (sched > 0 && pty.samples > 0) ? 0 : 1;
}
