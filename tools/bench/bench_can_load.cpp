// The drive buses' load, measured: the default mission (seed 1, or --seed N) with the arm, the
// gripper and the wheels all over their CiA 402 drives, every frame on each bus counted in
// 10 ms windows of board time (one SYNC cycle) with its exact bits on the wire (stuffing from its
// own content, hal/drivers/can_bits.hpp) and its worst case for its length. Per bus: the mean
// over the mission and the fullest window, in kbit/s of a 500 kbit/s bus; then the same for the
// two buses' frames on one bus (the plan not taken), and each with a console over CAN at its
// peak on it (10 replies of 8 bytes a 10 ms tick, 1350 bits worst).
//
// Options: --seed N, --out DIR (storage; default bench-can-load).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "boards/emulator/emulator_board.hpp"
#include "firmware/firmware.hpp"
#include "hal/drivers/can_bits.hpp"
#include "hal/drivers/memory_serial.hpp"

using namespace magpie;

namespace {

constexpr std::uint64_t kWindowUs = 10000;
constexpr double kBusBitsPerS = 500000;
constexpr std::uint32_t kConsolePeakBits = 10 * 135;  // a console tick's 10 full frames, worst case

// Frames seen on one bus, in windows of board time.
struct Meter {
  const hal::Clock* clock = nullptr;
  std::vector<std::uint32_t> exact, worst;  // bits per window
  std::uint64_t frames = 0;
  void add(const hal::CanFrame& f) {
    const std::size_t w = static_cast<std::size_t>(clock->now_us() / kWindowUs);
    if (w >= exact.size()) {
      exact.resize(w + 1, 0);
      worst.resize(w + 1, 0);
    }
    exact[w] += hal::can_frame_bits(f);
    worst[w] += hal::can_frame_bits_worst(f);
    ++frames;
  }
  static void on_frame(void* ctx, const hal::CanFrame& f) { static_cast<Meter*>(ctx)->add(f); }
};

double kbit_s(double bits_per_window) { return bits_per_window / (kWindowUs * 1e-6) / 1000.0; }

void report(const char* name, const std::vector<std::uint32_t>& exact, const std::vector<std::uint32_t>& worst,
            std::uint32_t extra) {
  double se = 0, sw = 0;
  std::uint32_t pe = 0, pw = 0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    se += exact[i];
    sw += worst[i];
    pe = std::max(pe, exact[i]);
    pw = std::max(pw, worst[i]);
  }
  const double n = exact.empty() ? 1.0 : static_cast<double>(exact.size());
  const double full = kBusBitsPerS * kWindowUs * 1e-6;
  std::printf("%-34s mean %6.1f kbit/s exact %6.1f worst | fullest 10 ms %5u bits exact %5u worst = %5.1f %% %5.1f %%\n",
              name, kbit_s((se + extra * n) / n), kbit_s((sw + extra * n) / n), pe + extra, pw + extra,
              100.0 * (pe + extra) / full, 100.0 * (pw + extra) / full);
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 1;
  std::string out = "bench-can-load";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--seed") == 0) seed = std::strtoull(argv[i + 1], nullptr, 10);
    else if (std::strcmp(argv[i], "--out") == 0) out = argv[i + 1];
  }
  std::filesystem::remove_all(out);
  emu::EmulatorOptions opt;
  opt.seed = seed;
  opt.storage_root = out;
  opt.can_arm = opt.can_gripper = opt.can_wheels = true;
  emu::EmulatorBoard board(opt);
  fw::Firmware fw(board);
  hal::MemorySerial port;
  Meter meters[hal::kDriveBuses];
  for (int b = 0; b < hal::kDriveBuses; ++b) {
    meters[b].clock = &board.clock();
    // What the drives send arrives at the firmware's end, what the firmware sends at theirs.
    if (!board.drive_bus(b)->subscribe(0, 0, &Meter::on_frame, &meters[b]) ||
        !board.drives_end(b).subscribe(0, 0, &Meter::on_frame, &meters[b])) {
      std::fprintf(stderr, "bench_can_load: cannot subscribe to bus %d\n", b);
      return 1;
    }
  }
  if (Status s = fw.init(); !s) {
    std::fprintf(stderr, "bench_can_load: %s\n", s.message());
    return 1;
  }
  if (auto c = fw.attach_console(port); !c) {
    std::fprintf(stderr, "bench_can_load: %s\n", c.error().text);
    return 1;
  }
  fw.freeze();
  port.push("mission start 1.05 0 0.525\nmission wait 1800\n");
  for (long k = 0; k < 400000; ++k) {
    fw.tick();
    if (port.output().find("ok mission state=") != std::string::npos) break;
  }
  const std::string text = port.take_output();
  const std::size_t at = text.find("ok mission state=");
  std::printf("bench_can_load seed %llu: %s\n", static_cast<unsigned long long>(seed),
              at == std::string::npos ? "mission did not end" : text.substr(at, text.find('\n', at) - at).c_str());
  std::printf("frames: arm bus %llu, base bus %llu over %.1f s of board time\n",
              static_cast<unsigned long long>(meters[0].frames), static_cast<unsigned long long>(meters[1].frames),
              board.clock().now_us() * 1e-6);
  std::vector<std::uint32_t> both_e(std::max(meters[0].exact.size(), meters[1].exact.size()), 0), both_w = both_e;
  for (const Meter& m : meters)
    for (std::size_t i = 0; i < m.exact.size(); ++i) {
      both_e[i] += m.exact[i];
      both_w[i] += m.worst[i];
    }
  report("arm bus (joints 1-6)", meters[0].exact, meters[0].worst, 0);
  report("arm bus + console at its peak", meters[0].exact, meters[0].worst, kConsolePeakBits);
  report("base bus (gripper, wheels)", meters[1].exact, meters[1].worst, 0);
  report("one bus for all nine", both_e, both_w, 0);
  report("one bus for all nine + console", both_e, both_w, kConsolePeakBits);
  return 0;
}
