#include "firmware/run_options.hpp"

#include <cstdlib>
#include <cstring>
#include <string_view>
#include <utility>

#include "firmware/command.hpp"

namespace magpie::cli {

const char* run_usage() {
  return "usage: magpie run [--board emulator] [--console stdio|pty|slcan|socketcan:IFACE] [--script FILE] [--fast|--realtime]\n"
         "                  [--seed N] [--out DIR] [--scene FILE] [--duration SECONDS]\n"
         "                  [--stopwatch counted|wall|thread] [--arm can|hal]\n"
         "                  [--gripper can|hal] [--wheels can|hal] [--drives can|hal]\n";
}

Result<RunOptions> parse_run_options(int argc, char** argv) {
  RunOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&](const char* name) -> Result<std::string> {
      if (i + 1 >= argc) return Error::make(Err::bad_argument, "%s needs a value", name);
      return std::string(argv[++i]);
    };
    if (a == "--fast") {
      o.realtime = false;
    } else if (a == "--realtime") {
      o.realtime = true;
    } else if (a == "--board" || a == "--console" || a == "--script" || a == "--out" || a == "--seed" ||
               a == "--scene" || a == "--duration" || a == "--stopwatch" || a == "--arm" ||
               a == "--gripper" || a == "--wheels" || a == "--drives") {
      auto v = value(argv[i]);
      if (!v) return v.error();
      if (a == "--board") o.board = *v;
      if (a == "--console") o.console = *v;
      if (a == "--script") o.script = *v;
      if (a == "--out") o.out = *v;
      if (a == "--scene") o.scene = *v;
      if (a == "--stopwatch") o.stopwatch = *v;
      if (a == "--arm") o.arm = *v;
      if (a == "--gripper") o.gripper = *v;
      if (a == "--wheels") o.wheels = *v;
      if (a == "--drives") o.arm = o.gripper = o.wheels = *v;
      if (a == "--seed") {
        auto s = fw::parse_long(*v, "--seed", 0, 2147483647L);
        if (!s) return s.error();
        o.seed = static_cast<std::uint64_t>(*s);
      }
      if (a == "--duration") {
        auto d = fw::parse_double(*v, "--duration");
        if (!d) return d.error();
        if (*d < 0) return Error::make(Err::out_of_range, "--duration must be >= 0");
        o.duration_s = *d;
      }
    } else {
      return Error::make(Err::bad_argument, "unknown option '%s'", argv[i]);
    }
  }
  const bool socketcan = o.console.rfind("socketcan:", 0) == 0 && o.console.size() > 10;
  if (o.console != "stdio" && o.console != "pty" && o.console != "slcan" && !socketcan)
    return Error::make(Err::bad_argument, "--console must be stdio, pty, slcan or socketcan:IFACE, not '%s'",
                       o.console.c_str());
  if (o.stopwatch != "counted" && o.stopwatch != "wall" && o.stopwatch != "thread")
    return Error::make(Err::bad_argument, "--stopwatch must be counted, wall or thread, not '%s'", o.stopwatch.c_str());
  const std::pair<const char*, const std::string*> devices[] = {{"--arm", &o.arm}, {"--gripper", &o.gripper},
                                                                 {"--wheels", &o.wheels}};
  for (const auto& [name, v] : devices)
    if (*v != "can" && *v != "hal")
      return Error::make(Err::bad_argument, "%s must be can or hal, not '%s'", name, v->c_str());
  return o;
}

}  // namespace magpie::cli
