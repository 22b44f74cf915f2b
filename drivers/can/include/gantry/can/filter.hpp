#pragma once
// Receive filters shared by every CAN medium. The semantics are SocketCAN's CAN_RAW_FILTER: a frame
// passes a filter when (frame.id & mask) == (filter.id & mask), and passes a list when it passes
// any entry. An empty list lets everything through, which is also the kernel's default.

#include <cstdint>
#include <span>

#include "gantry/can/frame.hpp"

namespace gantry::can {

struct Filter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  // kStandardIdMask: exactly this identifier; 0: every identifier

  // A filter for one identifier, and one for a block such as "all TPDO1" (0x180 with mask 0x780).
  static constexpr Filter exact(std::uint32_t id) { return {id, kStandardIdMask}; }
  static constexpr Filter range(std::uint32_t id, std::uint32_t mask) { return {id, mask}; }

  constexpr bool matches(std::uint32_t frame_id) const { return (frame_id & mask) == (id & mask); }
};

inline bool passes(std::span<const Filter> filters, const Frame& frame) {
  if (filters.empty()) return true;
  for (const Filter& f : filters) {
    if (f.matches(frame.id)) return true;
  }
  return false;
}

}  // namespace gantry::can
