// Boots the firmware in-process on the emulator board with a memory console.
#pragma once
#include <memory>
#include <string>

#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/emulator_commands.hpp"
#include "firmware/firmware.hpp"
#include "hal/drivers/memory_serial.hpp"

namespace magpie::test {

struct Booted {
  explicit Booted(std::uint64_t seed = 1, const std::string& storage = "test-tmp/storage", bool can_arm = false)
      : board(options(seed, storage, can_arm)), emu_console(board), fw(board) {}
  explicit Booted(const emu::EmulatorOptions& o) : board(o), emu_console(board), fw(board) {}
  static emu::EmulatorOptions options(std::uint64_t seed, const std::string& storage, bool can_arm) {
    emu::EmulatorOptions o{seed, false, storage};
    o.can_arm = can_arm;
    return o;
  }
  // Every drive over CAN: the arm on the arm's bus, the gripper and the wheels on the base's.
  static emu::EmulatorOptions all_can(std::uint64_t seed, const std::string& storage) {
    emu::EmulatorOptions o = options(seed, storage, true);
    o.can_gripper = o.can_wheels = true;
    return o;
  }

  // Returns false (and fills why) if any init stage fails.
  bool boot(std::string& why) {
    cli::RunOptions opt;
    Status s = fw.init();
    if (s) s = emu_console.init(opt);
    if (s) s = fw.add_commands(emu_console.commands());
    if (!s) {
      why = s.message();
      return false;
    }
    auto c = fw.attach_console(port);
    if (!c) {
      why = c.error().text;
      return false;
    }
    console = *c;
    fw.freeze();
    return true;
  }

  // Sends one line and ticks until its final reply; returns everything the console wrote.
  std::string send(const std::string& line, int max_ticks = 200000) {
    const auto before = console->counters();
    port.push(line);
    port.push("\n");
    for (int i = 0; i < max_ticks; ++i) {
      fw.tick();
      const auto now = console->counters();
      if (now.ok + now.errors > before.ok + before.errors) break;
    }
    return port.take_output();
  }

  emu::EmulatorBoard board;
  emu::EmulatorConsole emu_console;
  fw::Firmware fw;
  hal::MemorySerial port;
  fw::Console* console = nullptr;
};

// The last line of a reply (its final line).
inline std::string final_line(const std::string& out) {
  std::string s = out;
  while (!s.empty() && s.back() == '\n') s.pop_back();
  const auto nl = s.rfind('\n');
  return nl == std::string::npos ? s : s.substr(nl + 1);
}

// Whether a reply line starts with `prefix`.
inline bool starts(const std::string& line, const char* prefix) { return line.rfind(prefix, 0) == 0; }

}  // namespace magpie::test
