#pragma once
// The meaning of SDO abort codes (CiA 301 table 22; the codes are in cia301.hpp).

#include <cstdint>

#include "gantry/canopen/cia301.hpp"

namespace gantry::canopen {

// Meaning of an abort code; "unknown SDO abort code" for codes outside the table.
const char* sdo_abort_text(std::uint32_t code);

}  // namespace gantry::canopen
