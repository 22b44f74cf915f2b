#pragma once
// `gantryctl plan`: interpolate with given durations, or plan time-optimally under limits.

#include <ostream>

namespace gantry::cli {

// Exit codes of gantryctl, shared by every sub-command (packaging/man/gantryctl.extra, "Exit
// status", says them to the user in the same words).
enum ExitCode : int {
  kExitOk = 0,
  kExitRefused = 1,  // understood but refused: infeasible, too few via points, refused by gantryd
  kExitUsage = 2,    // bad command line or unreadable / malformed input file
  kExitFault = 3,    // a fault stopped the job
  kExitTimeout = 4,  // the daemon did not answer in time
};

int run_plan(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace gantry::cli
