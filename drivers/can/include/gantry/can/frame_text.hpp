#pragma once
// A frame in the notation of can-utils (cansend / candump): "123#DEADBEEF", "080#", "123#R".
// Used in logs, in docs that show cansend lines, and by tests that replay such lines.

#include <optional>
#include <string>
#include <string_view>

#include "gantry/can/frame.hpp"

namespace gantry::can {

std::string to_cansend(const Frame& frame);
// Parses "ID#DATA" (3 hex digits of id, 0..8 bytes of hex data, optional '.' separators, or "R"
// for a remote frame). Returns nothing for anything else.
std::optional<Frame> parse_cansend(std::string_view text);

}  // namespace gantry::can
