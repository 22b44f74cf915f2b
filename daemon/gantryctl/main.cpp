// gantryctl: the command-line client of gantryd. Sub-commands live in their own files.

#include <cstring>
#include <iostream>

#include "plan_command.hpp"

namespace {

const char* kHelp =
    "usage: gantryctl COMMAND [options]\n\n"
    "Commands:\n"
    "  plan      plan a trajectory through via points (offline, no daemon needed)\n\n"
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
  std::cerr << "gantryctl: unknown command '" << command << "' (see gantryctl --help)\n";
  return kExitUsage;
}
