#pragma once
// PDO objects of CiA 301 and the one mapping this master uses for cyclic synchronous position:
// RPDO1 = controlword + target position, TPDO1 = statusword + position actual.

#include <cstdint>
#include <optional>

#include "can/frame.hpp"
#include "canopen/cob_id.hpp"

namespace gantry::canopen {

// Communication parameter objects (sub 1 COB-ID, sub 2 transmission type) and mapping objects.
constexpr std::uint16_t rpdo_communication(int n) { return static_cast<std::uint16_t>(0x1400 + n); }
constexpr std::uint16_t rpdo_mapping(int n) { return static_cast<std::uint16_t>(0x1600 + n); }
constexpr std::uint16_t tpdo_communication(int n) { return static_cast<std::uint16_t>(0x1800 + n); }
constexpr std::uint16_t tpdo_mapping(int n) { return static_cast<std::uint16_t>(0x1A00 + n); }

inline constexpr std::uint32_t kPdoCobIdInvalid = 0x80000000u;  // bit 31: PDO disabled
inline constexpr std::uint8_t kTransmissionSynchronous = 1;     // act/send at every SYNC

// Default COB-ID of RPDO/TPDO number n (0-based) for a node.
constexpr std::uint32_t rpdo_cob_id(int n, std::uint8_t node) { return kCobRpdo[n] + node; }
constexpr std::uint32_t tpdo_cob_id(int n, std::uint8_t node) { return kCobTpdo[n] + node; }

// A mapping entry: (index << 16) | (subindex << 8) | length in bits.
constexpr std::uint32_t pdo_mapping_entry(std::uint16_t index, std::uint8_t subindex,
                                          std::uint8_t bits) {
  return (std::uint32_t{index} << 16) | (std::uint32_t{subindex} << 8) | bits;
}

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
