#pragma once
// The CAN identifiers of the job protocol: two consecutive ids from a configurable base inside
// 0x680..0x6DF, a range the CANopen predefined connection set leaves free for every node id.

#include <cstdint>

namespace gantry::daemon::protocol {

inline constexpr std::uint32_t kFreeRangeFirst = 0x680;
inline constexpr std::uint32_t kFreeRangeLast = 0x6DF;
inline constexpr std::uint32_t kDefaultBaseId = 0x680;

struct ProtocolIds {
  std::uint32_t base = kDefaultBaseId;
  std::uint32_t command() const { return base; }    // anyone -> daemon
  std::uint32_t reply() const { return base + 1; }  // daemon -> anyone
};

// Whether both ids of a base lie inside the free range.
constexpr bool valid_base_id(std::uint32_t base) {
  return base >= kFreeRangeFirst && base + 1 <= kFreeRangeLast;
}

}  // namespace gantry::daemon::protocol
