#include "gantry/canopen/cia402.hpp"

#include <cstdio>

namespace gantry::canopen {

Cia402State decode_statusword(std::uint16_t sw) {
  // The 0x4F group first: fault reaction (0x0F) would also match quick stop active under 0x6F.
  switch (sw & 0x4F) {
    case 0x00:
      return Cia402State::kNotReadyToSwitchOn;
    case 0x40:
      return Cia402State::kSwitchOnDisabled;
    case 0x0F:
      return Cia402State::kFaultReactionActive;
    case 0x08:
      return Cia402State::kFault;
    default:
      break;
  }
  switch (sw & 0x6F) {
    case 0x21:
      return Cia402State::kReadyToSwitchOn;
    case 0x23:
      return Cia402State::kSwitchedOn;
    case 0x27:
      return Cia402State::kOperationEnabled;
    case 0x07:
      return Cia402State::kQuickStopActive;
    default:
      return Cia402State::kUnknown;
  }
}

const char* to_string(Cia402State state) {
  switch (state) {
    case Cia402State::kUnknown:
      return "unknown";
    case Cia402State::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case Cia402State::kSwitchOnDisabled:
      return "switch on disabled";
    case Cia402State::kReadyToSwitchOn:
      return "ready to switch on";
    case Cia402State::kSwitchedOn:
      return "switched on";
    case Cia402State::kOperationEnabled:
      return "operation enabled";
    case Cia402State::kQuickStopActive:
      return "quick stop active";
    case Cia402State::kFaultReactionActive:
      return "fault reaction active";
    case Cia402State::kFault:
      return "fault";
  }
  return "unknown";
}

const char* to_string(Cia402Request request) {
  switch (request) {
    case Cia402Request::kNone:
      return "none";
    case Cia402Request::kEnable:
      return "enable";
    case Cia402Request::kDisable:
      return "disable";
    case Cia402Request::kQuickStop:
      return "quick stop";
    case Cia402Request::kFaultReset:
      return "fault reset";
  }
  return "unknown";
}

const char* to_string(RequestStatus status) {
  switch (status) {
    case RequestStatus::kIdle:
      return "idle";
    case RequestStatus::kRunning:
      return "running";
    case RequestStatus::kDone:
      return "done";
    case RequestStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

Cia402Drive::Cia402Drive(std::uint8_t node_id, const Cia402Config& config)
    : node_(node_id), config_(config) {
  if (config_.fault_reset_hold_cycles < 1) config_.fault_reset_hold_cycles = 1;
}

namespace {
bool in_fault(Cia402State s) {
  return s == Cia402State::kFault || s == Cia402State::kFaultReactionActive;
}
}  // namespace

void Cia402Drive::on_feedback(const CspFeedback& fb, std::int64_t now, EventSink& events) {
  const Cia402State previous = state_;
  const std::uint16_t previous_sw = statusword_;
  const bool resumed = !has_feedback_;
  statusword_ = fb.statusword;
  position_actual_ = fb.position_actual;
  state_ = decode_statusword(fb.statusword);
  has_feedback_ = true;
  // After a gap in the feedback the old hold target may be far from where the axis is now, even if
  // the drive stayed enabled; re-seed it so a resumed RPDO never asks for a jump.
  if (state_ != Cia402State::kOperationEnabled || resumed) hold_target_ = fb.position_actual;
  if (state_ != previous) {
    since_ = now;
    since_state_ = state_;
  }
  if (in_fault(state_) && !in_fault(previous)) {
    events.push(
        {EventKind::kDriveFault, node_, statusword_, static_cast<std::uint32_t>(previous), now});
  }
  const bool following_error = !outside_csp_ && state_ == Cia402State::kOperationEnabled &&
                               (statusword_ & statusword::kFollowingError) != 0;
  const bool had_following_error = !outside_csp_ && previous == Cia402State::kOperationEnabled &&
                                   (previous_sw & statusword::kFollowingError) != 0;
  if (following_error && !had_following_error) {
    events.push({EventKind::kFollowingError, node_, statusword_, 0, now});
  }
  // Out of operation enabled without a fault (reported above) and without being asked (a request
  // of the master's own replaces the finished enable): the drive stopped following its targets by
  // itself, e.g. it quick-stopped on losing the master's heartbeat while the master was stalled.
  // Nothing else would tell the master, which would go on streaming targets to it.
  if (previous == Cia402State::kOperationEnabled && state_ != previous && !in_fault(state_) &&
      request_ == Cia402Request::kEnable && status_ == RequestStatus::kDone) {
    events.push({EventKind::kLeftOperationEnabled, node_, statusword_,
                 static_cast<std::uint32_t>(state_), now});
  }
}

void Cia402Drive::invalidate_feedback(std::int64_t now, EventSink& events) {
  has_feedback_ = false;
  state_ = Cia402State::kUnknown;
  since_ = now;
  since_state_ = state_;
  if (status_ == RequestStatus::kRunning) {
    fail(now, events, "the drive's feedback (TPDO1) went stale", controlword_);
  }
}

void Cia402Drive::request(Cia402Request r, std::int64_t now) {
  request_ = r;
  status_ = r == Cia402Request::kNone ? RequestStatus::kIdle : RequestStatus::kRunning;
  reason_[0] = '\0';
  since_ = now;
  since_state_ = state_;
  reset_phase_ = 0;
  reset_high_cycles_ = 0;
  released_at_ = now;
}

std::int64_t Cia402Drive::timeout_for_current() const {
  return request_ == Cia402Request::kQuickStop ? config_.quick_stop_timeout_ns
                                               : config_.transition_timeout_ns;
}

void Cia402Drive::fail(std::int64_t now, EventSink& events, const char* what, std::uint16_t sent) {
  std::snprintf(reason_.data(), reason_.size(),
                "node %u %s: %s (state '%s', statusword 0x%04X, controlword 0x%04X)", node_,
                to_string(request_), what, to_string(state_), statusword_, sent);
  status_ = RequestStatus::kFailed;
  events.push({EventKind::kStateMachineFailed, node_, static_cast<std::uint32_t>(request_),
               static_cast<std::uint32_t>(state_), now});
}

void Cia402Drive::succeed(std::int64_t now, EventSink& events) {
  status_ = RequestStatus::kDone;
  events.push({EventKind::kStateMachineDone, node_, static_cast<std::uint32_t>(request_),
               static_cast<std::uint32_t>(state_), now});
}

std::uint16_t Cia402Drive::step(std::int64_t now, EventSink& events) {
  namespace cw = controlword;
  if (status_ != RequestStatus::kRunning) return controlword_;

  if (!has_feedback_) {
    // Never act on a state we have not seen; wait for a statusword, within the usual limit.
    if (now - since_ > config_.transition_timeout_ns) {
      fail(now, events, "no statusword from the drive", controlword_);
    }
    return controlword_;
  }

  const bool stuck = now - since_ > timeout_for_current();
  switch (request_) {
    case Cia402Request::kNone:
      break;

    case Cia402Request::kEnable:
      switch (state_) {
        case Cia402State::kOperationEnabled:
          succeed(now, events);
          return controlword_;
        case Cia402State::kFault:
        case Cia402State::kFaultReactionActive:
          fail(now, events, "drive is in fault; a fault reset is needed first", controlword_);
          return controlword_;
        case Cia402State::kSwitchOnDisabled:
          controlword_ = cw::kShutdown;
          break;
        case Cia402State::kReadyToSwitchOn:
          controlword_ = cw::kSwitchOn;
          break;
        case Cia402State::kSwitchedOn:
          // The RPDO carrying 0x0F carries hold_target(), the actual position; see on_feedback.
          controlword_ = cw::kEnableOperation;
          break;
        case Cia402State::kQuickStopActive:
          controlword_ = cw::kDisableVoltage;  // back to switch on disabled, then start over
          break;
        case Cia402State::kNotReadyToSwitchOn:
        case Cia402State::kUnknown:
          controlword_ = cw::kDisableVoltage;  // the drive moves on by itself; wait
          break;
      }
      if (stuck) fail(now, events, "drive did not reach the next state in time", controlword_);
      return controlword_;

    case Cia402Request::kDisable:
      switch (state_) {
        case Cia402State::kReadyToSwitchOn:
        case Cia402State::kSwitchOnDisabled:
        case Cia402State::kFault:
        case Cia402State::kNotReadyToSwitchOn:
          // Power stage is off in each of these; nothing further to do.
          succeed(now, events);
          return controlword_;
        case Cia402State::kQuickStopActive:
          controlword_ = cw::kDisableVoltage;
          break;
        default:
          controlword_ = cw::kShutdown;
          break;
      }
      if (stuck) fail(now, events, "drive did not disable in time", controlword_);
      return controlword_;

    case Cia402Request::kQuickStop:
      switch (state_) {
        case Cia402State::kQuickStopActive:
        case Cia402State::kSwitchOnDisabled:
        case Cia402State::kFault:
        case Cia402State::kNotReadyToSwitchOn:
          succeed(now, events);
          return controlword_;
        default:
          controlword_ = cw::kQuickStop;
          break;
      }
      if (stuck) fail(now, events, "drive did not complete the quick stop in time", controlword_);
      return controlword_;

    case Cia402Request::kFaultReset:
      if (state_ == Cia402State::kFaultReactionActive) {
        // The drive is still braking; the reset only counts once it is in fault.
        controlword_ = cw::kDisableVoltage;
        if (now - since_ > config_.fault_reset_timeout_ns) {
          fail(now, events, "drive stayed in fault reaction", controlword_);
        }
        return controlword_;
      }
      if (reset_phase_ == 0) {
        if (state_ != Cia402State::kFault) {
          controlword_ = cw::kDisableVoltage;
          succeed(now, events);
          return controlword_;
        }
        if (controlword_ & cw::kFaultReset) {
          controlword_ = cw::kDisableVoltage;  // bit 7 was high: a low cycle first makes the edge
          return controlword_;
        }
        reset_phase_ = 1;
      }
      if (reset_phase_ == 1) {
        controlword_ = cw::kFaultReset;
        if (++reset_high_cycles_ >= config_.fault_reset_hold_cycles) {
          reset_phase_ = 2;
          released_at_ = now;
        }
        return controlword_;
      }
      controlword_ = cw::kDisableVoltage;
      if (state_ != Cia402State::kFault) {
        succeed(now, events);
      } else if (now - released_at_ > config_.fault_reset_timeout_ns) {
        fail(now, events, "drive stayed in fault after the reset edge", cw::kFaultReset);
      }
      return controlword_;
  }
  return controlword_;
}

}  // namespace gantry::canopen
