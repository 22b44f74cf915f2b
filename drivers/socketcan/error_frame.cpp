#include "gantry/socketcan/error_frame.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

namespace gantry::can {

BusEvent decode_error_frame(std::uint32_t can_id, const std::uint8_t* data,
                            std::int64_t timestamp_ns) {
  const std::uint32_t cls = can_id & CAN_ERR_MASK;
  const std::uint8_t ctrl = data[1];
  BusEvent e;
  e.timestamp_ns = timestamp_ns;
  e.detail = (cls & 0xFFFFu) | (static_cast<std::uint32_t>(ctrl) << 16) |
             (static_cast<std::uint32_t>(data[2]) << 24);

  const bool crtl = (cls & CAN_ERR_CRTL) != 0;
  if (cls & CAN_ERR_BUSOFF) {
    e.kind = BusEventKind::kBusOff;
  } else if (cls & CAN_ERR_RESTARTED) {
    e.kind = BusEventKind::kRestarted;
  } else if (crtl && (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))) {
    e.kind = BusEventKind::kErrorPassive;
  } else if (crtl && (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING))) {
    e.kind = BusEventKind::kErrorWarning;
  } else if (crtl && (ctrl & CAN_ERR_CRTL_ACTIVE)) {
    // Back to error active after passive or warning: good news, but not a restart after bus-off,
    // so nothing the master must re-boot for; it ends an error-passive period.
    e.kind = BusEventKind::kErrorActive;
  } else if (crtl) {
    e.kind = BusEventKind::kControllerProblem;  // RX/TX buffer overflow, unspecified
  } else if (cls & CAN_ERR_TX_TIMEOUT) {
    e.kind = BusEventKind::kTxTimeout;
  } else {
    e.kind = BusEventKind::kOther;  // lost arbitration, protocol, transceiver, no ACK, bus error
  }
  return e;
}

}  // namespace gantry::can
