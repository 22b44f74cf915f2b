#pragma once
// The one PDO mapping this master uses for cyclic synchronous position: RPDO1 = controlword +
// target position, TPDO1 = statusword + position actual. The PDO objects are in cia301.hpp.

#include <cstdint>
#include <optional>

#include "gantry/can/frame.hpp"
#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

// Default COB-ID of RPDO/TPDO number n (0-based) for a node.
constexpr std::uint32_t rpdo_cob_id(int n, std::uint8_t node) { return kCobRpdo[n] + node; }
constexpr std::uint32_t tpdo_cob_id(int n, std::uint8_t node) { return kCobTpdo[n] + node; }

// RPDO1 as this master maps it: 0x6040 controlword (16 bit) + 0x607A target position (32 bit).
inline constexpr std::uint8_t kRpdo1Length = 6;
can::Frame pack_rpdo1(std::uint8_t node, std::uint16_t controlword, std::int32_t target_position);

// TPDO1 as this master maps it: 0x6041 statusword (16 bit) + 0x6064 position actual (32 bit).
struct CspFeedback {
  std::uint16_t statusword = 0;
  std::int32_t position_actual = 0;
};
inline constexpr std::uint8_t kTpdo1Length = 6;
// nullopt if the frame is not TPDO1 of `node` or too short (a length error is never guessed at).
std::optional<CspFeedback> parse_tpdo1(const can::Frame& frame, std::uint8_t node);

}  // namespace gantry::canopen
