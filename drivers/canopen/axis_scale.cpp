#include "gantry/canopen/axis_scale.hpp"

#include <cmath>
#include <limits>

namespace gantry::canopen {

bool AxisScale::valid() const {
  return std::isfinite(counts_per_mm) && counts_per_mm > 0.0 && (sign == 1 || sign == -1);
}

std::optional<std::int32_t> AxisScale::to_counts(double mm) const {
  if (!valid() || !std::isfinite(mm)) return std::nullopt;
  const double counts =
      static_cast<double>(sign) * mm * counts_per_mm + static_cast<double>(offset_counts);
  // std::round: halves away from zero, the same for both directions of the axis.
  const double rounded = std::round(counts);
  if (rounded < static_cast<double>(std::numeric_limits<std::int32_t>::min()) ||
      rounded > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    return std::nullopt;
  }
  return static_cast<std::int32_t>(rounded);
}

double AxisScale::to_mm(std::int32_t counts) const {
  return (static_cast<double>(counts) - static_cast<double>(offset_counts)) /
         (static_cast<double>(sign) * counts_per_mm);
}

}  // namespace gantry::canopen
