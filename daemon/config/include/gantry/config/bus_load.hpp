#pragma once
// How much of the CAN bus one cycle takes: SYNC + one RPDO and one TPDO per drive (6 bytes each:
// controlword / statusword + target / actual position) + the heartbeats' share, each frame at its
// worst-case length with bit stuffing. The cycle must fit into its period at the bitrate.

#include <cstdint>

namespace gantry::daemon::config {

// Worst-case bits on the wire of a classic base-format frame with `data_bytes` bytes, the
// interframe space included: 8n + 47 fixed bits + floor((34 + 8n - 1) / 4) stuff bits (the
// 34 + 8n bits from SOF to the end of the CRC are subject to stuffing, one stuff bit per 4 bits
// at worst after the first).
int worst_case_frame_bits(int data_bytes);

struct BusLoadInput {
  int drives = 3;
  std::uint32_t bitrate = 1'000'000;
  std::uint32_t cycle_period_us = 1000;
  int sync_bytes = 0;  // 0, or 1 with a SYNC counter
  int pdo_bytes = 6;   // RPDO1 and TPDO1
  std::uint32_t master_heartbeat_ms = 100;
  std::uint32_t drive_heartbeat_ms = 100;
};

struct BusLoad {
  double bits_per_cycle = 0.0;  // on average, heartbeats included
  double bits_available = 0.0;  // bitrate * period
  double load = 0.0;            // bits_per_cycle / bits_available
};

BusLoad bus_load(const BusLoadInput& in);

inline constexpr double kBusLoadWarning = 0.70;  // above: warn (little room for SDO, EMCY, jobs)
inline constexpr double kBusLoadLimit = 1.00;    // above: refuse the configuration

}  // namespace gantry::daemon::config
