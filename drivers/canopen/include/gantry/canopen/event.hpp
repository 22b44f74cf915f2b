#pragma once
// Fixed-size event records: how the protocol logic reports problems from the cyclic path without
// strings or allocation. A normal thread drains them and turns them into log lines with to_string()
// and the decoders (emcy_error_text, cia402 state names, ...).

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace gantry::canopen {

enum class EventKind : std::uint8_t {
  kHeartbeatBootTimeout,  // no heartbeat at all within the boot timeout; code = timeout ms
  kHeartbeatLost,         // heartbeats stopped for longer than the consumer time; code = ms silent
  kHeartbeatRecovered,    // heartbeats came back after a loss; code = NMT state byte
  kNodeRebooted,          // boot-up frame after the node had been operational
  kNmtStateChanged,       // code = new NMT state byte, detail = previous one
  kEmcy,                  // code = EMCY error code, detail = error register
  kEmcyCleared,           // EMCY with error code 0x0000 (error reset / no error)
  kTpdoSilence,           // code = cycles without TPDO1
  kTpdoRecovered,         // TPDO1 arrived again after silence
  kDriveFault,            // drive entered fault / fault reaction; code = statusword
  kFollowingError,        // statusword bit 13 rose while operation enabled; code = statusword
  kStateMachineFailed,  // a CiA 402 request did not complete; code = Cia402Request, detail = state
  kStateMachineDone,    // a CiA 402 request completed; code = Cia402Request
  kBootDone,            // node configured and started
  kBootFailed,  // boot sequence failed; code = SDO abort code (0 = timeout/other), detail = step
  kSyncMissed,  // the cycle came late; code = number of SYNC periods skipped
  kTargetRejected,  // a cycle target was refused; code = reason (see Master), detail = |step|
  // The drive left operation enabled by itself (not in fault, not asked to) while the master held
  // it enabled, e.g. its own quick stop when the master's heartbeat stopped (0x1016 / 0x6007);
  // code = statusword, detail = the new state.
  kLeftOperationEnabled,
  // The CAN controller went bus-off: no frame got through, every drive counts as lost and the
  // cycle stays stopped until the drives are booted again (Master::on_bus_off); node 0.
  kBusOff,
  // Homing (mode 6, Master::home) ended: done with code = the drive's actual position (counts, as
  // int32 bits) at homing attained, back in CSP; or failed with code = Homing::failure_code()
  // (the reason text: Master::homing(i).failure_reason()).
  kHomingDone,
  kHomingFailed,
  // A drive is not there: its boot timed out (detail = index << 8 | subindex of the object the
  // SDO timed out on) or its heartbeat stopped (detail = 0); code = ms until its boot is tried
  // again. Raised once when the drive goes missing, not at every retry; kBootDone ends it.
  kNodeMissing,
};

const char* to_string(EventKind kind);

struct Event {
  EventKind kind = EventKind::kEmcy;
  std::uint8_t node = 0;  // 0 = the master itself
  std::uint32_t code = 0;
  std::uint32_t detail = 0;
  std::int64_t time_ns = 0;
};

class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void push(const Event& event) = 0;
};

// Bounded FIFO of events. When full, new events are counted and dropped: the first events of a
// cascade usually name the cause, the later ones are its consequences.
template <std::size_t Capacity>
class EventQueue final : public EventSink {
 public:
  void push(const Event& event) override {
    if (size_ == Capacity) {
      ++dropped_;
      return;
    }
    events_[(head_ + size_) % Capacity] = event;
    ++size_;
  }
  std::optional<Event> pop() {
    if (size_ == 0) return std::nullopt;
    Event e = events_[head_];
    head_ = (head_ + 1) % Capacity;
    --size_;
    return e;
  }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::uint64_t dropped() const { return dropped_; }
  void clear() { head_ = size_ = 0; }

 private:
  std::array<Event, Capacity> events_{};
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace gantry::canopen
