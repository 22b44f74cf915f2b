#include "gantry/protocol/units.hpp"

#include <limits>

namespace gantry::daemon::protocol {

namespace {
template <class Int>
std::optional<Int> to_grid(double value, double unit) {
  if (!std::isfinite(value)) return std::nullopt;
  const double scaled = value / unit;
  const double rounded = std::round(scaled);
  // A job file value between grid points would be silently moved by the wire format: refuse it.
  if (std::fabs(scaled - rounded) > 1e-3) return std::nullopt;
  if (rounded < static_cast<double>(std::numeric_limits<Int>::min()) ||
      rounded > static_cast<double>(std::numeric_limits<Int>::max())) {
    return std::nullopt;
  }
  return static_cast<Int>(rounded);
}
}  // namespace

std::optional<std::int32_t> position_from_mm(double mm) {
  return to_grid<std::int32_t>(mm, kMmPerPositionUnit);
}
std::optional<std::uint32_t> limit_from_si(double v) {
  return to_grid<std::uint32_t>(v, kLimitUnit);
}
std::optional<std::int32_t> jerk_from_si(double v) { return to_grid<std::int32_t>(v, kJerkUnit); }

}  // namespace gantry::daemon::protocol
