#pragma once
// Decoding of SocketCAN error frames (linux/can/error.h) into can::BusEvent. Pure function, kept
// apart from the socket code so the host unit tests can check it on a kernel without CAN.

#include <cstdint>

#include "gantry/can/bus.hpp"

namespace gantry::can {

// can_id: the received identifier including CAN_ERR_FLAG and the error class bits; data: the 8 data
// bytes of the error frame. One frame can carry several classes; the event gets the most severe
// (bus-off, restarted, error passive, error warning, controller problem, TX timeout, other).
//
// BusEvent::detail packs the raw information for the log: bits 0-15 the error class
// (can_id & CAN_ERR_MASK, classes fit in 10 bits), bits 16-23 the controller status byte (data[1]),
// bits 24-31 the protocol violation type (data[2]).
BusEvent decode_error_frame(std::uint32_t can_id, const std::uint8_t* data,
                            std::int64_t timestamp_ns);

}  // namespace gantry::can
