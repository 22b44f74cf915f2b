#include "gantry/config/drive_setup.hpp"

#include <algorithm>
#include <cmath>

namespace gantry::daemon::config {

canopen::DriveSetup drive_setup(const Config& c, int axis) {
  return drive_setup(c, BusDrive{c.axes[axis].node_id, axis, c.axes[axis].scale, false});
}

canopen::DriveSetup drive_setup(const Config& c, const BusDrive& drive) {
  const int axis = drive.axis;
  canopen::DriveSetup d;
  d.node_id = drive.node_id;
  d.master_node_id = c.master_node_id;
  d.cycle_period_us = c.cycle_period_us;
  d.master_heartbeat_timeout_ms = c.drive_consumer_heartbeat_ms;
  d.producer_heartbeat_ms = c.drive_producer_heartbeat_ms;
  d.following_error_window = c.following_error_counts(drive.scale);
  d.homing = c.homing_setup(axis, drive.scale);
  // The last line of defence against a jump: no target may step by more than the axis moves in
  // a cycle at its velocity limit, x 1.5, plus two counts of rounding.
  const AxisLimits& l = c.axes[axis].limits;
  const double step =
      std::max(-l.v_min, l.v_max) * c.cycle_period_us * 1e-6 * 1.5 * drive.scale.counts_per_mm +
      2.0;
  d.max_target_step_counts = static_cast<std::int32_t>(std::min(std::ceil(step), 2.0e9));
  if (const DriveFileConfig* f = c.drive(d.node_id)) {
    for (const VendorWriteConfig& w : f->sdo) {
      const std::uint64_t mask = w.size >= 4 ? 0xFFFFFFFFull : (1ull << (8 * w.size)) - 1;
      d.vendor_writes.push_back(
          {w.index, w.subindex,
           static_cast<std::uint32_t>(static_cast<std::uint64_t>(w.value) & mask), w.size});
    }
  }
  return d;
}

}  // namespace gantry::daemon::config
