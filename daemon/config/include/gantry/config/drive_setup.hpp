#pragma once
// What the configuration tells the CANopen master about one drive: the boot's values
// (canopen::DriveSetup) of an axis, its vendor writes included. One place, so that gantryd's boot
// and `gantryctl check-eds` check the same sequence.

#include "gantry/canopen/node_boot.hpp"
#include "gantry/config/config.hpp"

namespace gantry::daemon::config {

// The setup of axis `axis` (an index into config.axes). Vendor writes whose size is still 0
// (to be taken from the EDS, see drive_eds.hpp) are passed on with size 0.
canopen::DriveSetup drive_setup(const Config& config, int axis);
// The same for any drive on the bus: the second drive of a dual-drive axis gets its axis's
// limits and homing in its own counts.
canopen::DriveSetup drive_setup(const Config& config, const BusDrive& drive);

}  // namespace gantry::daemon::config
