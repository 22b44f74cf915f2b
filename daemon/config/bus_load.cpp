#include "gantry/config/bus_load.hpp"

namespace gantry::daemon::config {

int worst_case_frame_bits(int n) { return 8 * n + 47 + (34 + 8 * n - 1) / 4; }

BusLoad bus_load(const BusLoadInput& in) {
  BusLoad r;
  const double period_s = in.cycle_period_us * 1e-6;
  double bits = worst_case_frame_bits(in.sync_bytes);
  bits += 2.0 * in.drives * worst_case_frame_bits(in.pdo_bytes);
  // Heartbeats are 1 byte; each producer sends one per its period, a fraction of a frame per cycle.
  const double hb = worst_case_frame_bits(1);
  if (in.master_heartbeat_ms > 0) bits += hb * period_s / (in.master_heartbeat_ms * 1e-3);
  if (in.drive_heartbeat_ms > 0) bits += in.drives * hb * period_s / (in.drive_heartbeat_ms * 1e-3);
  r.bits_per_cycle = bits;
  r.bits_available = in.bitrate * period_s;
  r.load = r.bits_available > 0 ? bits / r.bits_available : 1e9;
  return r;
}

}  // namespace gantry::daemon::config
