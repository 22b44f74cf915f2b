#pragma once
// One line of text per reply, for gantryctl and the daemon log:
// "job 7: REJECTED COMMIT: bad_checksum (checksum at COMMIT does not match ...; field 4, index
// 2027)".

#include <string>

#include "gantry/protocol/reply.hpp"

namespace gantry::daemon::protocol {

// Name of a command byte ("COMMIT", "POINT_Y"), "0x99" for an unknown one.
std::string command_name(std::uint8_t command);
std::string to_text(const Reply& reply);

}  // namespace gantry::daemon::protocol
