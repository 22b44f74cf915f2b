#pragma once
// NMT: the master's network management commands, and the NMT states a node reports in its
// heartbeat.

#include <cstdint>

#include "gantry/can/frame.hpp"

namespace gantry::canopen {

enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

// Node state as carried in the heartbeat byte, after masking the toggle bit 7 (bits 0..6).
inline constexpr std::uint8_t kHeartbeatStateMask = 0x7F;
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
  kUnknown = 0xFF,  // nothing heard yet, or a value outside CiA 301
};

inline constexpr std::uint8_t kNmtAllNodes = 0;

// The 2-byte NMT frame; node 0 addresses every node on the bus.
can::Frame make_nmt_command(NmtCommand command, std::uint8_t node);

NmtState nmt_state_from_heartbeat(std::uint8_t byte);

const char* to_string(NmtCommand command);
const char* to_string(NmtState state);

}  // namespace gantry::canopen
