#pragma once
// `gantryctl check-eds FILE [--config gantryd.toml] [--node N]`: does a drive described by FILE
// (an EDS, CiA 306) accept the boot gantryd would run on it? Offline; the same check gantryd
// makes before it opens the bus (config/drive_eds.hpp).

#include <ostream>

namespace gantry::cli {

// Prints "ok" or every refusal, one a line. Exit 0 ok, 1 refused, 2 bad command line or an
// unreadable or malformed EDS or configuration.
int run_check_eds(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace gantry::cli
