#pragma once
// How much of a cycle the cyclic traffic occupies on a classic CAN bus, so the daemon can refuse
// (or warn about) a cycle period the bus cannot carry.

#include <cstdint>

namespace gantry::canopen {

// Bits on the wire of a classic data frame with an 11-bit identifier and `len` data bytes,
// including the 3-bit interframe space: without stuff bits, and with the most stuff bits possible.
constexpr int frame_bits_nominal(int len) { return 47 + 8 * len; }
constexpr int frame_bits_worst(int len) {
  // Stuffing covers SOF .. CRC (34 + 8 len bits): at most one stuff bit per 4 bits after the
  // first 5.
  return frame_bits_nominal(len) + (34 + 8 * len - 1) / 4;
}

struct BusLoad {
  int bits_nominal = 0;  // per cycle
  int bits_worst = 0;
  double load_nominal = 0.0;  // fraction of the cycle (1.0 = the bus is full)
  double load_worst = 0.0;
};

// One SYNC, one RPDO and one TPDO per drive; PDO lengths in bytes (6 = CSP mapping of this
// master), SYNC length 0 or 1 (with counter).
BusLoad cyclic_bus_load(int drives, std::uint32_t cycle_period_us, std::uint32_t bitrate,
                        int rpdo_len = 6, int tpdo_len = 6, int sync_len = 0);

}  // namespace gantry::canopen
