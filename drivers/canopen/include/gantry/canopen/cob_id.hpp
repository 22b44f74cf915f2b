#pragma once
// Identifiers of the CiA 301 predefined connection set. Each function code plus the node id gives
// the frame identifier; keeping them in one place makes the dispatch in the master readable.

#include <cstdint>

namespace gantry::canopen {

inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;  // + node (0x081..0x0FF; 0x080 alone is SYNC)
inline constexpr std::uint32_t kCobTpdo[4] = {0x180, 0x280, 0x380, 0x480};  // + node
inline constexpr std::uint32_t kCobRpdo[4] = {0x200, 0x300, 0x400, 0x500};  // + node
inline constexpr std::uint32_t kCobSdoResponse = 0x580;  // server -> client, + node
inline constexpr std::uint32_t kCobSdoRequest = 0x600;   // client -> server, + node
inline constexpr std::uint32_t kCobHeartbeat = 0x700;    // + node

inline constexpr std::uint8_t kMaxNodeId = 127;

// An identifier of the predefined set is a 4-bit function code above a 7-bit node id.
inline constexpr std::uint32_t kFunctionCodeMask = 0x780;
inline constexpr std::uint32_t kNodeIdMask = 0x07F;

constexpr bool is_valid_node_id(unsigned node) { return node >= 1 && node <= kMaxNodeId; }

// Splits an identifier of the predefined set into its function code and node id.
constexpr std::uint32_t function_code(std::uint32_t cob_id) { return cob_id & kFunctionCodeMask; }
constexpr std::uint8_t node_of(std::uint32_t cob_id) {
  return static_cast<std::uint8_t>(cob_id & kNodeIdMask);
}

}  // namespace gantry::canopen
