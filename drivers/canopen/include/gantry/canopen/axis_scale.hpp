#pragma once
// Per-axis conversion between millimetres (the planner's unit) and drive counts (the CANopen
// boundary): counts = sign * mm * counts_per_mm + offset, rounded to the nearest count.

#include <cstdint>
#include <optional>

namespace gantry::canopen {

struct AxisScale {
  double counts_per_mm = 1000.0;   // > 0
  int sign = 1;                    // +1 or -1: the drive's positive direction vs the axis
  std::int32_t offset_counts = 0;  // drive counts at axis position 0 mm

  bool valid() const;
  // nullopt when mm is not finite or the result does not fit an int32 (0x607A is I32).
  std::optional<std::int32_t> to_counts(double mm) const;
  double to_mm(std::int32_t counts) const;
};

}  // namespace gantry::canopen
