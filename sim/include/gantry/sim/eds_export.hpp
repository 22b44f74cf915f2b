#pragma once
// The object dictionary of a simulated drive written as an EDS (CiA 306, INI form), so that a
// master's EDS check (drivers/canopen/include/gantry/canopen/eds_check.hpp) can be run against a
// file another program wrote: `gantry-sim --export-eds FILE`, shipped as examples/gantry-sim.eds.
// The text depends on the dictionary alone (no date, no host), so the shipped file can be compared
// byte for byte.

#include <string>

#include "gantry/sim/drive.hpp"

namespace gantry::sim {

// The EDS of `drive`. COB-IDs of the PDOs are written relative to the node id ($NODEID+0x180).
std::string export_eds(const Drive& drive, const DriveConfig& config);

}  // namespace gantry::sim
