#pragma once
// How many axes a gantry may have, and what they are called. The planning core handles any
// number; everything sized at compile time for the RT path (the setpoint, the ring, the trace
// row, the job assembler) and the job protocol's POINT frames 0x10 + axis are sized by this one
// constant (docs/configuration.md, "Axes").

#include <array>
#include <string_view>

namespace gantry::daemon::protocol {

inline constexpr int kMaxAxes = 6;

// The axis names a configuration may use ([axes.<name>]), in axis order: the linear axes x, y, z
// and the rotary axes about them a, b, c (ISO 841). A machine's axes are those it configures,
// in this order: an XY table is x, y; a pick-and-place head x, y, z, c.
inline constexpr std::array<std::string_view, kMaxAxes> kAxisNames = {"x", "y", "z", "a", "b", "c"};

// The axis count of the 3-axis gantry the job protocol was first made for: what the decoder
// assumes when it is not told the machine's.
inline constexpr int kGantryAxes = 3;

}  // namespace gantry::daemon::protocol
