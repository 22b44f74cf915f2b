#pragma once
// Fixed-point units of the wire format. Positions are whole micrometres so that a person can type
// them; limits are hundredths so that 0.01 mm/s resolution fits 32 bits up to 42 km/s.

#include <cmath>
#include <cstdint>
#include <optional>

namespace gantry::daemon::protocol {

inline constexpr double kMmPerPositionUnit = 0.001;  // int32 position: 1 um
inline constexpr double kLimitUnit = 0.01;           // uint32 limit: 0.01 mm/s, mm/s^2, mm/s^3
inline constexpr double kJerkUnit = 0.01;            // int32 cycle jerk: 0.01 mm/s^3

inline double position_to_mm(std::int32_t um) { return um * kMmPerPositionUnit; }
inline double limit_to_si(std::uint32_t v) { return v * kLimitUnit; }
inline double jerk_to_si(std::int32_t v) { return v * kJerkUnit; }

// Inverse conversions; nothing when the value does not round-trip exactly enough (off the grid by
// more than a thousandth of a unit) or does not fit the field.
std::optional<std::int32_t> position_from_mm(double mm);
std::optional<std::uint32_t> limit_from_si(double v);
std::optional<std::int32_t> jerk_from_si(double v);

}  // namespace gantry::daemon::protocol
