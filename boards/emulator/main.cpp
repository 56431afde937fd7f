// The magpie executable on the emulator board: the board instance is built here and handed
// to the firmware; subcommands render, plan, model run the same code offline.
#include <cstdio>
#include <cstring>
#include <string_view>

#include "boards/emulator/emulator_board.hpp"
#include "boards/emulator/emulator_commands.hpp"
#include "boards/emulator/render_cli.hpp"
#include "firmware/cli.hpp"

namespace {

void usage() {
  std::printf(
      "magpie %s (board emulator)\n"
      "usage: magpie [run] [options]     boot the firmware (see 'magpie run --help')\n"
      "       magpie render ...          render a dataset of wrist-camera views\n"
      "       magpie model ...           build a 3D model from images\n"
      "       magpie plan ...            plan grasps on a model\n"
      "       magpie version\n",
      MAGPIE_VERSION);
}

int run(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--help") == 0) {
      std::fputs(magpie::cli::run_usage(), stdout);
      return 0;
    }
  auto opt = magpie::cli::parse_run_options(argc, argv);
  if (!opt) {
    std::fprintf(stderr, "error:%d %s\n%s", static_cast<int>(opt.error().code), opt.error().text,
                 magpie::cli::run_usage());
    return 2;
  }
  if (opt->board != "emulator") {
    std::fprintf(stderr, "error:%d this binary is built for board 'emulator', not '%s'\n",
                 static_cast<int>(magpie::Err::config), opt->board.c_str());
    return 2;
  }
  magpie::emu::EmulatorOptions eo;
  eo.seed = opt->seed;
  eo.realtime = opt->realtime;
  eo.storage_root = opt->out;
  eo.can_arm = opt->arm == "can";
  eo.can_gripper = opt->gripper == "can";
  eo.can_wheels = opt->wheels == "can";
  eo.stopwatch = opt->stopwatch == "wall"     ? magpie::emu::Stopwatch::wall
                 : opt->stopwatch == "thread" ? magpie::emu::Stopwatch::thread
                                              : magpie::emu::Stopwatch::counted;
  magpie::emu::EmulatorBoard board(eo);
  magpie::emu::EmulatorConsole emu_console(board);
  if (auto s = emu_console.init(*opt); !s) {
    std::fprintf(stderr, "error:%d %s\n", static_cast<int>(s.code()), s.message());
    return 1;
  }
  const magpie::fw::CommandGroup groups[] = {emu_console.commands()};
  return magpie::cli::run_main(board, *opt, groups);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string_view sub = argc > 1 ? argv[1] : "run";
  if (sub == "render") return magpie::emu::render_main(argc - 1, argv + 1);
  if (sub == "plan") return magpie::cli::plan_main(magpie::emu::kEmulatorBoard, argc - 1, argv + 1);
  if (sub == "model") return magpie::cli::model_main(argc - 1, argv + 1);
  if (sub == "version" || sub == "--version") {
    std::printf("magpie %s board=emulator\n", MAGPIE_VERSION);
    return 0;
  }
  if (sub == "help" || sub == "--help" || sub == "-h") {
    usage();
    return 0;
  }
  if (sub == "run") return run(argc - 1, argv + 1);
  if (!sub.empty() && sub[0] == '-') return run(argc, argv);  // options without a subcommand
  std::fprintf(stderr, "error:%d unknown subcommand '%s'\n", static_cast<int>(magpie::Err::unknown_command), argv[1]);
  usage();
  return 2;
}
