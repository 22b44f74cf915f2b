#pragma once
// gantry-sim's drive supplies on a schedule (--late, --absent, --vanish): drives that come up
// after the master, never, or go away and come back, for tests of a master that must wait for
// them (DriveConfig::power_*).

#include <string>
#include <string_view>
#include <vector>

#include "gantry/result.hpp"
#include "gantry/sim/drive.hpp"

namespace gantry::sim {

// Applies one option to the drive of its node:
//   --late NODE:SECONDS          powered SECONDS after the start
//   --absent NODE                never powered
//   --vanish NODE:AT[:FOR]       supply off AT seconds after the start, on again FOR seconds
//                                later (without FOR: for good)
// kBadInput (naming the option) on bad input or a node that is not simulated.
Status apply_power_option(std::string_view option, std::string_view value,
                          std::vector<DriveConfig>* drives);

}  // namespace gantry::sim
