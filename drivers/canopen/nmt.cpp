#include "gantry/canopen/nmt.hpp"

#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

can::Frame make_nmt_command(NmtCommand command, std::uint8_t node) {
  can::Frame f;
  f.id = kCobNmt;
  f.len = 2;
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

NmtState nmt_state_from_heartbeat(std::uint8_t byte) {
  switch (byte & kHeartbeatStateMask) {
    case 0x00:
      return NmtState::kBootUp;
    case 0x04:
      return NmtState::kStopped;
    case 0x05:
      return NmtState::kOperational;
    case 0x7F:
      return NmtState::kPreOperational;
    default:
      return NmtState::kUnknown;
  }
}

const char* to_string(NmtCommand command) {
  switch (command) {
    case NmtCommand::kStart:
      return "start";
    case NmtCommand::kStop:
      return "stop";
    case NmtCommand::kEnterPreOperational:
      return "enter pre-operational";
    case NmtCommand::kResetNode:
      return "reset node";
    case NmtCommand::kResetCommunication:
      return "reset communication";
  }
  return "unknown NMT command";
}

const char* to_string(NmtState state) {
  switch (state) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
    case NmtState::kUnknown:
      return "unknown";
  }
  return "unknown";
}

}  // namespace gantry::canopen
