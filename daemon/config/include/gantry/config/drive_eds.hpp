#pragma once
// Every drive with an EDS ([drives.<node>] eds) checked against the boot gantryd will run on it,
// before the bus is opened: the file is read and parsed, the vendor writes without `size` take
// the size of their object's data type, and canopen::check_boot_against_eds judges the sequence.
// gantryd refuses to start on any refusal; `gantryctl check-eds` prints them.

#include <functional>
#include <string>
#include <vector>

#include "gantry/canopen/eds.hpp"
#include "gantry/config/config.hpp"
#include "gantry/result.hpp"

namespace gantry::daemon::config {

// How a file is read: gantryd uses read_trusted_file, tests and gantryctl a plain read.
using FileReader = std::function<Result<std::string>(const std::string& path)>;

// Sizes of `drive`'s vendor writes from `eds` where the configuration gave none, and the check
// that every value fits its object's type. Returns the refusals ("node 2: [[drives.2.sdo]] on
// line 40: ...").
std::vector<std::string> resolve_vendor_writes(DriveFileConfig& drive, const canopen::eds::Eds& eds,
                                               const std::string& source);

// Reads, resolves and checks every [drives.<node>] that names an EDS; `config` gets the resolved
// sizes. Empty when every drive accepts its boot.
std::vector<std::string> check_drive_eds(Config& config, const FileReader& read);

}  // namespace gantry::daemon::config
