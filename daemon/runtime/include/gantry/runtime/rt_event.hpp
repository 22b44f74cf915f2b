#pragma once
// What leaves the RT loop for the log: fixed-size records through an SPSC queue, so the loop
// never formats, allocates, locks or blocks. A normal thread drains them into spdlog.

#include <atomic>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdint>

#include "gantry/canopen/event.hpp"

namespace gantry::runtime {

enum class RtEventKind : std::uint8_t {
  kCanopen,   // an event of the CANopen master (kind in `canopen_kind`)
  kBusEvent,  // a SocketCAN error frame / bus event (code = BusEventKind)
  // The ring ran dry while moving: the loop stops on its own ramp; code = ramp ms, detail 0 =
  // ramp, 1 = no ramp within the limits, the drives were told to quick-stop.
  kUnderrun,
  // The loop ran late enough to be a fault: code = consecutive late cycles (detail 0) or the
  // wake-up's lateness in us (detail 1).
  kOverrun,
  kJobStarted,        // first setpoint of a job sent; code = job id
  kJobFinished,       // last setpoint of a job sent; code = job id
  kTargetOutOfRange,  // a setpoint did not fit the drive's int32 counts; code = axis
  kDrivesEnabled,
  kDrivesDisabled,
  kBusErrorPassive,  // the CAN controller error passive longer than the bound; code = ms
  kDiscarded,        // setpoints of a job an underrun ended, dropped; code = how many so far
  // A drive's position, before or at its enable, far from the last known: node, code = um.
  kImplausiblePosition,
  // A dual-drive axis's drives apart beyond the skew window: node = the first, code = um,
  // detail = LoopFault::kSkew's.
  kSkew,
};

struct RtEvent {
  RtEventKind kind = RtEventKind::kCanopen;
  canopen::EventKind canopen_kind = canopen::EventKind::kEmcy;
  std::uint8_t node = 0;
  std::uint32_t code = 0;
  std::uint32_t detail = 0;
  std::int64_t time_ns = 0;
};

class RtEventQueue {
 public:
  explicit RtEventQueue(std::size_t capacity) : queue_(capacity) {}
  void push(const RtEvent& e) {  // RT thread: never blocks; a full queue drops and counts
    if (!queue_.push(e)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop(RtEvent& e) { return queue_.pop(e); }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  boost::lockfree::spsc_queue<RtEvent> queue_;
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace gantry::runtime
