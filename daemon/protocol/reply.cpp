#include "gantry/protocol/reply.hpp"

#include <type_traits>

#include "gantry/protocol/axes.hpp"

namespace gantry::daemon::protocol {

can::Frame encode_reply(const Reply& r, std::uint32_t id) {
  can::Frame f;
  f.id = id;
  std::uint8_t* d = f.data.data();
  std::visit(
      [&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        d[1] = v.job;
        if constexpr (std::is_same_v<T, Accepted>) {
          f.len = 4;
          d[0] = 0x80;
          d[2] = v.command;
          d[3] = v.info;
        } else if constexpr (std::is_same_v<T, Rejected>) {
          f.len = 7;
          d[0] = 0x81;
          d[2] = v.command;
          d[3] = static_cast<std::uint8_t>(v.code);
          d[4] = v.field;
          can::put_u16(d + 5, v.index);
        } else if constexpr (std::is_same_v<T, PlanResult>) {
          f.len = 8;
          d[0] = 0x82;
          d[2] = static_cast<std::uint8_t>(v.result);
          d[3] = v.budget_exhausted ? 1 : 0;
          can::put_u32(d + 4, v.total_time_ms);
        } else if constexpr (std::is_same_v<T, Progress>) {
          f.len = 8;
          d[0] = 0x83;
          d[2] = static_cast<std::uint8_t>(v.state);
          d[3] = v.percent;
          can::put_u32(d + 4, v.elapsed_ms);
        } else if constexpr (std::is_same_v<T, StatusReply>) {
          f.len = 8;
          d[0] = 0x84;
          d[2] = static_cast<std::uint8_t>(v.state);
          d[3] = v.queued;
          d[4] = static_cast<std::uint8_t>(v.last_error);
          d[5] = v.last_fault;
          d[6] = v.override_percent;
          d[7] = v.homed;
        } else if constexpr (std::is_same_v<T, Done>) {
          f.len = 8;
          d[0] = 0x85;
          d[2] = static_cast<std::uint8_t>(v.outcome);
          d[3] = v.job == 0 ? v.home_axis : 0;
          can::put_u32(d + 4, v.elapsed_ms);
        } else if constexpr (std::is_same_v<T, Fault>) {
          f.len = 8;
          d[0] = 0x86;
          d[2] = static_cast<std::uint8_t>(v.code);
          d[3] = v.axis;
          can::put_u32(d + 4, v.detail);
        }
      },
      r);
  return f;
}

namespace {
bool known_state(std::uint8_t s) { return s <= 10; }
}  // namespace

std::optional<Reply> decode_reply(const can::Frame& f) {
  if (f.rtr || f.len < 2) return std::nullopt;
  const std::uint8_t* d = f.data.data();
  switch (d[0]) {
    case 0x80:
      if (f.len != 4) return std::nullopt;
      return Accepted{d[1], d[2], d[3]};
    case 0x81:
      if (f.len != 7) return std::nullopt;
      return Rejected{d[1], d[2], static_cast<ProtocolError>(d[3]), d[4], can::get_u16(d + 5)};
    case 0x82:
      if (f.len != 8 || d[3] > 1) return std::nullopt;
      return PlanResult{d[1], static_cast<ProtocolError>(d[2]), d[3] == 1, can::get_u32(d + 4)};
    case 0x83:
      if (f.len != 8 || !known_state(d[2]) || d[3] > 100) return std::nullopt;
      return Progress{d[1], static_cast<StateCode>(d[2]), d[3], can::get_u32(d + 4)};
    case 0x84:
      // 6 bytes: a daemon from before bytes 6 (override) and 7 (homed mask).
      if ((f.len != 6 && f.len != 8) || !known_state(d[2])) return std::nullopt;
      if (f.len == 8 && d[6] > 150) return std::nullopt;  // above command.hpp kMaxOverridePercent
      return StatusReply{d[1],
                         static_cast<StateCode>(d[2]),
                         d[3],
                         static_cast<ProtocolError>(d[4]),
                         d[5],
                         static_cast<std::uint8_t>(f.len == 8 ? d[6] : 100),
                         static_cast<std::uint8_t>(f.len == 8 ? d[7] : 0)};
    case 0x85:
      if (f.len != 8 || d[2] > 3 || (d[1] != 0 && d[3] != 0)) return std::nullopt;
      return Done{d[1], static_cast<Outcome>(d[2]), can::get_u32(d + 4), d[3]};
    case 0x86:
      if (f.len != 8 || d[2] == 0 || d[2] > static_cast<std::uint8_t>(FaultCode::kSkew))
        return std::nullopt;
      return Fault{d[1], static_cast<FaultCode>(d[2]), d[3], can::get_u32(d + 4)};
    default:
      return std::nullopt;
  }
}

const char* to_string(StateCode s) {
  switch (s) {
    case StateCode::kDisabled:
      return "Disabled";
    case StateCode::kStandstill:
      return "Standstill";
    case StateCode::kPlanning:
      return "Planning";
    case StateCode::kDiscreteMotion:
      return "DiscreteMotion";
    case StateCode::kContinuousMotion:
      return "ContinuousMotion";
    case StateCode::kStopping:
      return "Stopping";
    case StateCode::kErrorStop:
      return "ErrorStop";
    case StateCode::kJogging:
      return "Jogging";
    case StateCode::kHeld:
      return "Held";
    case StateCode::kHoming:
      return "Homing";
    case StateCode::kWaitingForDrives:
      return "WaitingForDrives";
  }
  return "unknown";
}

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::kCompleted:
      return "completed";
    case Outcome::kStopped:
      return "stopped";
    case Outcome::kAborted:
      return "aborted";
    case Outcome::kFaulted:
      return "faulted";
  }
  return "unknown";
}

const char* to_string(FaultCode f) {
  switch (f) {
    case FaultCode::kFollowingError:
      return "following_error";
    case FaultCode::kTpdoSilence:
      return "tpdo_silence";
    case FaultCode::kHeartbeatLost:
      return "heartbeat_lost";
    case FaultCode::kDriveFault:
      return "drive_fault";
    case FaultCode::kBusOff:
      return "bus_off";
    case FaultCode::kSetpointUnderrun:
      return "setpoint_underrun";
    case FaultCode::kEnableFailed:
      return "enable_failed";
    case FaultCode::kCycleOverrun:
      return "cycle_overrun";
    case FaultCode::kStopFailed:
      return "stop_failed";
    case FaultCode::kImplausiblePosition:
      return "implausible_position";
    case FaultCode::kHomingFailed:
      return "homing_failed";
    case FaultCode::kSkew:
      return "skew";
  }
  return "unknown";
}

std::uint8_t jog_end_byte(std::uint8_t axis, JogEnd why) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(why) << 4 | (axis & 0x0F));
}

std::optional<JogEnded> jog_ended(const Done& d) {
  const std::uint8_t why = d.home_axis >> 4;
  if (d.job != 0 || why < 1 || why > static_cast<std::uint8_t>(JogEnd::kDistanceReached) ||
      (d.home_axis & 0x0F) >= kMaxAxes) {
    return std::nullopt;
  }
  return JogEnded{static_cast<std::uint8_t>(d.home_axis & 0x0F), static_cast<JogEnd>(why)};
}

const char* to_string(JogEnd why) {
  switch (why) {
    case JogEnd::kAtRest:
      return "at rest (JOG velocity 0)";
    case JogEnd::kDeadman:
      return "stopped by the dead-man (no JOG frame for deadman_ms)";
    case JogEnd::kStop:
      return "stopped by STOP / ABORT";
    case JogEnd::kSoftLimit:
      return "stopped at the soft limit";
    case JogEnd::kFault:
      return "stopped by a fault";
    case JogEnd::kDistanceReached:
      return "at rest at the target (JOG_DISTANCE)";
  }
  return "unknown";
}

}  // namespace gantry::daemon::protocol
