#pragma once
// CiA 402 (the drive profile): its objects, controlword and statusword bits and states, defined
// once for the master and the simulated drives; and the drive state machine seen from the master,
// which decodes the statusword, chooses the controlword for each cycle so that a requested
// transition (enable, disable, quick stop, fault reset) happens, and gives up with a reason when
// the drive does not move on in time. No allocation: it runs in the cyclic path.

#include <array>
#include <cstdint>

#include "gantry/canopen/event.hpp"
#include "gantry/canopen/pdo.hpp"

namespace gantry::canopen {

// Object indices of the drive profile (CiA 402 part 2) that this system uses.
namespace od {
inline constexpr std::uint16_t kAbortConnectionOption = 0x6007;  // reaction to a lost master
inline constexpr std::uint16_t kErrorCode = 0x603F;              // last EMCY code of the drive
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kQuickStopOption = 0x605A;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kFollowingErrorWindow = 0x6065;   // counts; 0xFFFFFFFF = off
inline constexpr std::uint16_t kFollowingErrorTimeout = 0x6066;  // ms
inline constexpr std::uint16_t kTargetPosition = 0x607A;
inline constexpr std::uint16_t kInterpolationPeriod = 0x60C2;  // sub 1 units, sub 2 exponent
inline constexpr std::uint16_t kFollowingErrorActual = 0x60F4;
inline constexpr std::uint16_t kHomeOffset = 0x607C;          // I32, counts
inline constexpr std::uint16_t kHomingMethod = 0x6098;        // I8
inline constexpr std::uint16_t kHomingSpeeds = 0x6099;        // sub 1 to the switch, 2 to zero
inline constexpr std::uint16_t kHomingAcceleration = 0x609A;  // U32, counts/s^2
inline constexpr std::uint16_t kSupportedDriveModes = 0x6502;
}  // namespace od

// The device profile number in the low 16 bits of object 0x1000 of a drive.
inline constexpr std::uint32_t kCia402Profile = 402;
// Modes of operation (0x6060 / 0x6061) this system uses.
inline constexpr std::int8_t kModeNone = 0;
inline constexpr std::int8_t kModeHoming = 6;
inline constexpr std::int8_t kModeCyclicSynchronousPosition = 8;

enum class Cia402State : std::uint8_t {
  kUnknown,  // no (fresh) statusword
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};

Cia402State decode_statusword(std::uint16_t statusword);
const char* to_string(Cia402State state);

namespace controlword {
// Bits 0..3 select the command; bit 2 (quick stop) is active low.
inline constexpr std::uint16_t kBitSwitchOn = 0x0001;
inline constexpr std::uint16_t kBitEnableVoltage = 0x0002;
inline constexpr std::uint16_t kBitQuickStop = 0x0004;
inline constexpr std::uint16_t kBitEnableOperation = 0x0008;
inline constexpr std::uint16_t kCommandBits = 0x000F;
// The commands (CiA 402 table of device control commands), the bits they need set.
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;
inline constexpr std::uint16_t kEnableOperation = 0x000F;
inline constexpr std::uint16_t kFaultReset = 0x0080;  // acts on the rising edge
inline constexpr std::uint16_t kHalt = 0x0100;
// Homing mode: 0 -> 1 starts the homing procedure, 1 -> 0 interrupts it.
inline constexpr std::uint16_t kHomingStart = 0x0010;
}  // namespace controlword

namespace statusword {
// Bits 0..6 carry the state (decode_statusword).
inline constexpr std::uint16_t kReadyToSwitchOn = 1u << 0;
inline constexpr std::uint16_t kSwitchedOn = 1u << 1;
inline constexpr std::uint16_t kOperationEnabled = 1u << 2;
inline constexpr std::uint16_t kFault = 1u << 3;
inline constexpr std::uint16_t kVoltageEnabled = 1u << 4;
inline constexpr std::uint16_t kQuickStop = 1u << 5;  // active low: 0 = quick stop active
inline constexpr std::uint16_t kSwitchOnDisabled = 1u << 6;
inline constexpr std::uint16_t kWarning = 1u << 7;
inline constexpr std::uint16_t kRemote = 1u << 9;
inline constexpr std::uint16_t kFollowsTarget = 1u << 12;  // CSP: drive follows the target
inline constexpr std::uint16_t kFollowingError = 1u << 13;
// Homing mode gives bits 10, 12 and 13 their own meaning (CiA 402 homing status table).
inline constexpr std::uint16_t kTargetReached = 1u << 10;
inline constexpr std::uint16_t kHomingAttained = 1u << 12;
inline constexpr std::uint16_t kHomingError = 1u << 13;
}  // namespace statusword

enum class Cia402Request : std::uint8_t { kNone, kEnable, kDisable, kQuickStop, kFaultReset };
enum class RequestStatus : std::uint8_t { kIdle, kRunning, kDone, kFailed };
const char* to_string(Cia402Request request);
const char* to_string(RequestStatus status);

struct Cia402Config {
  // Longest time the drive may stay in one state while the master waits for the next one.
  std::int64_t transition_timeout_ns = 500'000'000;
  // A quick stop runs a deceleration ramp first, so it gets its own, longer limit.
  std::int64_t quick_stop_timeout_ns = 3'000'000'000;
  // How long the drive may stay in fault after the reset edge was released.
  std::int64_t fault_reset_timeout_ns = 1'000'000'000;
  // Cycles the fault reset bit is held high; the drive must see it at (at least) one SYNC.
  int fault_reset_hold_cycles = 2;
};

class Cia402Drive {
 public:
  Cia402Drive(std::uint8_t node_id, const Cia402Config& config);

  // A fresh TPDO1. Reports faults and following errors as edges; while the drive is not in
  // operation enabled the hold target follows the actual position.
  void on_feedback(const CspFeedback& feedback, std::int64_t now, EventSink& events);
  // The feedback went stale (TPDO silence, heartbeat loss, bus-off): forget the cached state.
  void invalidate_feedback(std::int64_t now, EventSink& events);

  // Starting a request replaces the running one.
  void request(Cia402Request request, std::int64_t now);
  void enable(std::int64_t now) { request(Cia402Request::kEnable, now); }
  void disable(std::int64_t now) { request(Cia402Request::kDisable, now); }
  void quick_stop(std::int64_t now) { request(Cia402Request::kQuickStop, now); }
  void fault_reset(std::int64_t now) { request(Cia402Request::kFaultReset, now); }

  // Once per cycle, before the RPDO is built: advances the running request and returns the
  // controlword for this cycle.
  std::uint16_t step(std::int64_t now, EventSink& events);

  bool has_feedback() const { return has_feedback_; }
  Cia402State state() const { return state_; }
  std::uint16_t statusword() const { return statusword_; }
  std::int32_t position_actual() const { return position_actual_; }
  // The target to send while the drive is not following setpoints: its own actual position, so
  // enabling never makes it jump (a default zero target has made drives run to 0).
  std::int32_t hold_target() const { return hold_target_; }
  bool operation_enabled() const { return state_ == Cia402State::kOperationEnabled; }
  // Whether the drive is (or may be) in another mode than CSP, e.g. homing: bit 13 then is not a
  // following error, and no following error is reported from it.
  void set_outside_csp(bool outside) { outside_csp_ = outside; }
  bool outside_csp() const { return outside_csp_; }
  std::uint16_t controlword() const { return controlword_; }

  Cia402Request current_request() const { return request_; }
  RequestStatus request_status() const { return status_; }
  // Why the last request failed (empty unless request_status() == kFailed).
  const char* failure_reason() const { return reason_.data(); }
  std::uint8_t node_id() const { return node_; }

 private:
  void fail(std::int64_t now, EventSink& events, const char* what, std::uint16_t sent);
  void succeed(std::int64_t now, EventSink& events);
  std::int64_t timeout_for_current() const;

  std::uint8_t node_;
  Cia402Config config_;
  bool has_feedback_ = false;
  Cia402State state_ = Cia402State::kUnknown;
  std::uint16_t statusword_ = 0;
  std::int32_t position_actual_ = 0;
  std::int32_t hold_target_ = 0;
  std::uint16_t controlword_ = controlword::kDisableVoltage;
  bool outside_csp_ = false;

  Cia402Request request_ = Cia402Request::kNone;
  RequestStatus status_ = RequestStatus::kIdle;
  std::int64_t since_ = 0;  // when the drive entered its current state (or the request started)
  Cia402State since_state_ = Cia402State::kUnknown;
  // Fault reset edge: 0 = make sure bit 7 is low first, 1..hold = high, then released.
  int reset_phase_ = 0;
  int reset_high_cycles_ = 0;
  std::int64_t released_at_ = 0;
  std::array<char, 192> reason_{};
};

}  // namespace gantry::canopen
