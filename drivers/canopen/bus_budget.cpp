#include "gantry/canopen/bus_budget.hpp"

namespace gantry::canopen {

BusLoad cyclic_bus_load(int drives, std::uint32_t cycle_period_us, std::uint32_t bitrate,
                        int rpdo_len, int tpdo_len, int sync_len) {
  BusLoad b;
  b.bits_nominal = frame_bits_nominal(sync_len) +
                   drives * (frame_bits_nominal(rpdo_len) + frame_bits_nominal(tpdo_len));
  b.bits_worst = frame_bits_worst(sync_len) +
                 drives * (frame_bits_worst(rpdo_len) + frame_bits_worst(tpdo_len));
  const double bits_per_cycle = static_cast<double>(bitrate) * cycle_period_us * 1e-6;
  if (bits_per_cycle > 0) {
    b.load_nominal = b.bits_nominal / bits_per_cycle;
    b.load_worst = b.bits_worst / bits_per_cycle;
  }
  return b;
}

}  // namespace gantry::canopen
