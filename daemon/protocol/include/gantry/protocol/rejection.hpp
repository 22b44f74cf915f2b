#pragma once
// Why a frame was refused: the content of a REJECTED reply. `field` is the byte offset of the
// offending field inside the refused frame (kWholeFrame when no single field is to blame) and
// `index` gives the context the code documents (a point index, an axis, a length, a state).

#include <cstdint>

#include "gantry/protocol/protocol_error.hpp"

namespace gantry::daemon::protocol {

inline constexpr std::uint8_t kWholeFrame = 0xFF;

struct Rejection {
  std::uint8_t job = 0;      // the job the refused frame named (0 if none)
  std::uint8_t command = 0;  // byte 0 of the refused frame
  ProtocolError code = ProtocolError::kOk;
  std::uint8_t field = kWholeFrame;
  std::uint16_t index = 0;
  bool operator==(const Rejection&) const = default;
};

}  // namespace gantry::daemon::protocol
