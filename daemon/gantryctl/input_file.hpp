#pragma once
// Reading an input file named on gantryctl's command line (a job, points, an EDS, a
// configuration): the whole file, or an error that names it.

#include <string>

#include "gantry/result.hpp"

namespace gantry::cli {

Result<std::string> read_file(const std::string& path);

}  // namespace gantry::cli
