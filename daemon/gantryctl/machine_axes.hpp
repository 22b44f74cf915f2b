#pragma once
// The machine's axis names for gantryctl's output and arguments. The daemon's frames carry axis
// numbers only (0 = the first configured axis); with --config gantryctl names them as gantryd's
// configuration does, without it by the default names x, y, z, a, b, c in axis order (right for
// every machine whose axes are the first of those: XY, XYZ, XYZA ...).

#include <optional>
#include <string>
#include <vector>

#include "arguments.hpp"
#include "gantry/result.hpp"

namespace gantry::cli {

// The --config option that the commands naming axes take.
OptionSpec config_option();

// The names of the machine's axes: those of --config's [axes.*] tables, or empty (no --config).
Result<std::vector<std::string>> machine_axis_names(const Arguments& args);

// The name of axis `a`: the configured one, else the default name.
std::string axis_label(int a, const std::vector<std::string>& names);

// An axis given on the command line: a name (as axis_label gives it) or a number 0..5.
std::optional<int> parse_axis(const std::string& text, const std::vector<std::string>& names);

}  // namespace gantry::cli
