// gantryctl: the command-line client of gantryd. Sub-commands live in their own files.

#include <cstring>
#include <iostream>

#include "bus_commands.hpp"
#include "eds_command.hpp"
#include "identify_command.hpp"
#include "plan_command.hpp"
#include "trace_command.hpp"

namespace {

const char* kHelp =
    "usage: gantryctl COMMAND [options]\n\n"
    "Commands:\n"
    "  plan      plan a trajectory through via points (offline, no daemon needed)\n"
    "  submit    send a job file to gantryd over CAN and follow it until done\n"
    "  status    print gantryd's state\n"
    "  start     start a planned job (submitted with --no-start)\n"
    "  stop      controlled stop of the moving job\n"
    "  abort     controlled stop, and drop every queued job\n"
    "  reset     leave ErrorStop after a fault\n"
    "  power     on | off: enable or disable the drives\n"
    "  check-eds check a drive's EDS against the boot gantryd runs on it (offline)\n"
    "  trace     fetch the last job's trace (commanded vs actual per cycle) as CSV, and plot it\n"
    "  identify  fit an axis's structural mode (frequency, damping) to the last job's trace or,\n"
    "            with --excite, to that of a short move it makes\n"
    "  hold      bring the moving job to rest along its path (MC_Halt)\n"
    "  resume    continue the held job\n"
    "  override  PERCENT: feed override 0..150 % for the moving and the later jobs\n"
    "  home      x | y | z | all: home axes by their drives (CiA 402 homing mode)\n"
    "  jog       x | y | z VELOCITY: move one axis while it runs (MC_Jog, with a dead-man)\n\n"
    "Run 'gantryctl COMMAND --help' for the options of a command.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace gantry::cli;
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    std::cout << kHelp;
    return argc < 2 ? kExitUsage : kExitOk;
  }
  const std::string command = argv[1];
  if (command == "plan") return run_plan(argc, argv, 2, std::cout, std::cerr);
  if (command == "check-eds") return run_check_eds(argc, argv, 2, std::cout, std::cerr);
  if (command == "submit") return run_submit(argc, argv, 2, std::cout, std::cerr);
  if (command == "trace") return run_trace(argc, argv, 2, std::cout, std::cerr);
  if (command == "identify") return run_identify(argc, argv, 2, std::cout, std::cerr);
  if (command == "home") return run_home(argc, argv, 2, std::cout, std::cerr);
  if (command == "jog") return run_jog(argc, argv, 2, std::cout, std::cerr);
  for (const char* c :
       {"status", "start", "stop", "abort", "reset", "power", "hold", "resume", "override"}) {
    if (command == c) return run_control(argc, argv, 2, std::cout, std::cerr);
  }
  std::cerr << "gantryctl: unknown command '" << command << "' (see gantryctl --help)\n";
  return kExitUsage;
}
