#pragma once
// The one interface between CAN users (the CANopen master, gantry-sim, the job protocol) and a
// CAN medium: a SocketCAN interface (drivers/socketcan) or the in-process bus (drivers/can).
// Every call is non-blocking; waiting, if any, is the caller's business (poll on fd()).

#include <cstdint>
#include <optional>

#include "gantry/can/frame.hpp"

namespace gantry::can {

enum class SendResult {
  kSent,     // handed to the medium
  kQueued,   // the medium was busy; kept in the bounded user-space queue
  kDropped,  // the user-space queue was full too; the frame is lost (counted)
};

// Bus-level events (SocketCAN error frames, or injected on the in-process bus). kErrorActive:
// the controller is back to error active (after warning or passive; not a restart after bus-off).
enum class BusEventKind {
  kBusOff,
  kErrorPassive,
  kErrorWarning,
  kControllerProblem,
  kRestarted,
  kTxTimeout,
  kOther,
  kErrorActive
};
struct BusEvent {
  BusEventKind kind = BusEventKind::kOther;
  std::uint32_t detail = 0;  // raw error class / controller bits, for the log
  std::int64_t timestamp_ns = 0;
};

struct BusCounters {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t queued = 0;        // frames that went through the user-space queue
  std::uint64_t dropped = 0;       // frames lost because the user-space queue was full
  std::uint64_t enobufs = 0;       // times the kernel said ENOBUFS (or the medium was full)
  std::uint64_t error_frames = 0;  // error frames / bus events seen
  // Frames lost on the receive side because the receiver did not keep up: the kernel socket queue
  // (SO_RXQ_OVFL) or the in-process endpoint's bounded queue.
  std::uint64_t rx_overflow = 0;
};

class Bus {
 public:
  virtual ~Bus() = default;
  // Sends now if the medium accepts it, else queues it (bounded), else drops and counts it.
  virtual SendResult send(const Frame& frame) = 0;
  // Retries queued frames; call once per cycle (or when fd() is writable).
  virtual void flush() = 0;
  // Next received frame that passed the filters, if any.
  virtual std::optional<ReceivedFrame> receive() = 0;
  // Next bus event (error frame), if any.
  virtual std::optional<BusEvent> poll_event() = 0;
  virtual BusCounters counters() const = 0;
  // A file descriptor that becomes readable when a frame may be waiting, or -1.
  virtual int fd() const { return -1; }
};

}  // namespace gantry::can
