#pragma once
// Replies and status from the daemon (CAN id base + 1). The daemon encodes them, gantryctl and
// the tests decode them. Layouts: docs/job-protocol.md.

#include <cstdint>
#include <optional>
#include <variant>

#include "gantry/can/frame.hpp"
#include "gantry/protocol/rejection.hpp"

namespace gantry::daemon::protocol {

enum class ReplyCode : std::uint8_t {
  kAccepted = 0x80,
  kRejected = 0x81,
  kPlanResult = 0x82,
  kProgress = 0x83,
  kStatus = 0x84,
  kDone = 0x85,
  kFault = 0x86,
};

// The PLCopen state as it travels in STATUS / PROGRESS (docs/architecture.md, "State machine").
enum class StateCode : std::uint8_t {
  kDisabled = 0,
  kStandstill = 1,
  kPlanning = 2,
  kDiscreteMotion = 3,
  kContinuousMotion = 4,
  kStopping = 5,
  kErrorStop = 6,
  kHoming = 7,   // the drives home (HOME), PLCopen's Homing
  kHeld = 8,     // a job held on its path (HOLD): ramping to rest, or at rest, until RESUME or STOP
  kJogging = 9,  // one axis jogs (JOG, PLCopen's MC_Jog in ContinuousMotion) until it is at rest
  // Disabled, and some drive is not configured yet (booting, not there, gone): POWER is refused
  // until every drive is. STATUS byte 3 is then the mask of those drives (bit a = axis a).
  kWaitingForDrives = 10,
};

enum class Outcome : std::uint8_t { kCompleted = 0, kStopped = 1, kAborted = 2, kFaulted = 3 };

enum class FaultCode : std::uint8_t {
  kFollowingError = 1,        // a drive's following error left the window (axis set)
  kTpdoSilence = 2,           // no TPDO from a drive for the configured number of cycles
  kHeartbeatLost = 3,         // a drive's heartbeat stopped
  kDriveFault = 4,            // a drive reported a fault (detail = EMCY error code)
  kBusOff = 5,                // the CAN controller went bus-off
  kSetpointUnderrun = 6,      // the ring ran dry while a job was moving
  kEnableFailed = 7,          // a drive did not reach "operation enabled"
  kCycleOverrun = 8,          // the RT loop ran late: consecutive overruns, or one wake-up too late
  kStopFailed = 9,            // no controlled stop ramp: the drives were told to quick-stop
  kImplausiblePosition = 10,  // a drive's position jumped beyond what the axis can move
  kHomingFailed = 11,         // a drive's homing failed or timed out (axis set; detail = the cause)
  kSkew = 12,  // the two drives of a dual-drive axis apart beyond its skew window (detail: both)
};

struct Accepted {
  std::uint8_t job = 0;
  std::uint8_t command = 0;  // byte 0 of the accepted frame
  std::uint8_t info = 0;     // COMMIT: jobs ahead of this one (0 = planned next); else 0
  bool operator==(const Accepted&) const = default;
};
using Rejected = Rejection;
struct PlanResult {
  std::uint8_t job = 0;
  ProtocolError result = ProtocolError::kOk;
  bool budget_exhausted = false;    // the best plan found within the planner's budget
  std::uint32_t total_time_ms = 0;  // duration of the whole move, rounded up
  bool operator==(const PlanResult&) const = default;
};
struct Progress {
  std::uint8_t job = 0;
  StateCode state = StateCode::kDiscreteMotion;
  std::uint8_t percent = 0;  // 0..100 of the planned time
  std::uint32_t elapsed_ms = 0;
  bool operator==(const Progress&) const = default;
};
struct StatusReply {
  std::uint8_t job = 0;  // job moving, planning or planned and waiting for START; 0 = none
  StateCode state = StateCode::kDisabled;
  // Jobs committed and waiting behind it; in WaitingForDrives (no job can be queued) the axes
  // whose drive is not configured, bit a = axis a.
  std::uint8_t queued = 0;
  ProtocolError last_error = ProtocolError::kOk;
  std::uint8_t last_fault = 0;  // FaultCode of the last fault, 0 = none since the last reset
  std::uint8_t override_percent = 100;  // byte 6: the feed override (100 until it is set)
  std::uint8_t homed = 0;               // byte 7: bit a = axis a is homed
  bool operator==(const StatusReply&) const = default;
};
struct Done {
  std::uint8_t job = 0;
  Outcome outcome = Outcome::kCompleted;
  std::uint32_t elapsed_ms = 0;
  // Job 0 is the end of a HOME (no job has id 0): byte 3 = the HOME's axis byte (0..2, FF).
  std::uint8_t home_axis = 0;
  bool operator==(const Done&) const = default;
};
// Why a jog ended: DONE job 0 after a jog carries it in byte 3 (JogEnd << 4 | axis), which a HOME's
// axis byte (0..2, FF) never equals.
enum class JogEnd : std::uint8_t {
  kAtRest = 1,           // JOG velocity 0 brought the axis to rest (outcome completed)
  kDeadman = 2,          // no JOG frame for [jog] deadman_ms: the stop ramp (outcome stopped)
  kStop = 3,             // STOP (outcome stopped) or ABORT (outcome aborted): the stop ramp
  kSoftLimit = 4,        // the stop ramp that keeps the soft limit (outcome stopped)
  kFault = 5,            // a fault: the stop ramp of the drives that follow (outcome faulted)
  kDistanceReached = 6,  // a JOG_DISTANCE ended at rest at its target (outcome completed)
};
std::uint8_t jog_end_byte(std::uint8_t axis, JogEnd why);
// The axis and the reason of a DONE that ends a jog; nothing for any other DONE.
struct JogEnded {
  std::uint8_t axis = 0;
  JogEnd why = JogEnd::kAtRest;
};
std::optional<JogEnded> jog_ended(const Done& d);
const char* to_string(JogEnd why);

struct Fault {
  std::uint8_t job = 0;
  FaultCode code = FaultCode::kDriveFault;
  std::uint8_t axis = 0xFF;  // 0..2, 0xFF = not axis-specific
  std::uint32_t detail = 0;
  bool operator==(const Fault&) const = default;
};

using Reply = std::variant<Accepted, Rejected, PlanResult, Progress, StatusReply, Done, Fault>;

can::Frame encode_reply(const Reply& r, std::uint32_t id);
// Nothing when the frame is no well-formed reply (unknown code, wrong length).
std::optional<Reply> decode_reply(const can::Frame& f);

const char* to_string(StateCode s);
const char* to_string(Outcome o);
const char* to_string(FaultCode f);

}  // namespace gantry::daemon::protocol
