#include "gantry/sim/cia402_device.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gantry::sim {

namespace {

namespace od = canopen::od;
using DT = DataType;
using A = Access;
namespace cw = canopen::controlword;
namespace sw = canopen::statusword;
namespace er = canopen::error_register;
namespace emcy = canopen::emcy;

constexpr std::int64_t kMsNs = 1'000'000;
constexpr std::int64_t kU32Max = 0xFFFFFFFFll;

constexpr std::int8_t kModeCsp = canopen::kModeCyclicSynchronousPosition;
constexpr std::int8_t kModeHoming = canopen::kModeHoming;

// EMCY error code classes (the high byte, CiA 301 table 21).
constexpr std::uint16_t kEmcyClassMask = 0xFF00;
constexpr std::uint16_t kEmcyCommunication = 0x8100;
constexpr std::uint16_t kEmcyProtocol = 0x8200;
constexpr std::uint16_t kEmcyDeviceProfile = 0x8600;

}  // namespace

std::uint8_t error_register_for(std::uint16_t code) {
  if (code == 0) return 0;
  std::uint8_t reg = er::kGeneric;
  const std::uint16_t cls = code & kEmcyClassMask;
  if (cls == kEmcyCommunication || cls == kEmcyProtocol) reg |= er::kCommunication;
  if (cls == kEmcyDeviceProfile) reg |= er::kDeviceProfile;
  return reg;
}

void Cia402Device::add_objects(ObjectDictionary& od) {
  od.add(od::kErrorCode, 0, DT::kU16, A::kReadOnly, 0, 0, 0xFFFF, kTpdo, "error code");
  od.add(od::kAbortConnectionOption, 0, DT::kI16, A::kReadWrite, 1, 0, 3, kNoPdo,
         "abort connection option code");
  od.add(od::kControlword, 0, DT::kU16, A::kReadWrite, 0, 0, 0xFFFF, kRpdo, "controlword");
  od.add(od::kStatusword, 0, DT::kU16, A::kReadOnly, 0, 0, 0xFFFF, kTpdo, "statusword");
  od.add(od::kQuickStopOption, 0, DT::kI16, A::kReadWrite, 2, 0, 8, kNoPdo,
         "quick stop option code");
  od.add(od::kModesOfOperation, 0, DT::kI8, A::kReadWrite, 0, -128, 127, kRpdo,
         "modes of operation");
  od.add(od::kModesDisplay, 0, DT::kI8, A::kReadOnly, 0, -128, 127, kTpdo,
         "modes of operation display");
  od.add(od::kPositionActual, 0, DT::kI32, A::kReadOnly, 0, INT32_MIN, INT32_MAX, kTpdo,
         "position actual");
  od.add(od::kFollowingErrorWindow, 0, DT::kU32, A::kReadWrite, 10000, 0, kU32Max, kNoPdo,
         "following error window");
  od.add(od::kFollowingErrorTimeout, 0, DT::kU16, A::kReadWrite, 100, 0, 0xFFFF, kNoPdo,
         "following error timeout");
  od.add(od::kTargetPosition, 0, DT::kI32, A::kReadWrite, 0, INT32_MIN, INT32_MAX, kAnyPdo,
         "target position");
  od.add(od::kInterpolationPeriod, 0, DT::kU8, A::kConst, 2, 0, 0xFF, kNoPdo,
         "interpolation period: entries");
  od.add(od::kInterpolationPeriod, 1, DT::kU8, A::kReadWrite, 1, 0, 0xFF, kNoPdo,
         "interpolation period units");
  od.add(od::kInterpolationPeriod, 2, DT::kI8, A::kReadWrite, -3, -6, 0, kNoPdo,
         "interpolation period index");
  od.add(od::kFollowingErrorActual, 0, DT::kI32, A::kReadOnly, 0, INT32_MIN, INT32_MAX, kTpdo,
         "following error");
  // CSP (bit 7) and homing (bit 5).
  od.add(od::kSupportedDriveModes, 0, DT::kU32, A::kConst, (1u << 7) | (1u << 5), 0, kU32Max,
         kNoPdo, "supported drive modes");
  // Homing (mode 6): method 0 = none chosen (homing then ends in a homing error).
  od.add(od::kHomeOffset, 0, DT::kI32, A::kReadWrite, 0, INT32_MIN, INT32_MAX, kNoPdo,
         "home offset");
  od.add(od::kHomingMethod, 0, DT::kI8, A::kReadWrite, 0, -128, 127, kNoPdo, "homing method");
  od.add(od::kHomingSpeeds, 0, DT::kU8, A::kConst, 2, 0, 0xFF, kNoPdo, "homing speeds: entries");
  od.add(od::kHomingSpeeds, 1, DT::kU32, A::kReadWrite, 20000, 0, kU32Max, kNoPdo,
         "homing speed to switch");
  od.add(od::kHomingSpeeds, 2, DT::kU32, A::kReadWrite, 2000, 0, kU32Max, kNoPdo,
         "homing speed to zero");
  od.add(od::kHomingAcceleration, 0, DT::kU32, A::kReadWrite, 200000, 0, kU32Max, kNoPdo,
         "homing acceleration");
  od.name_object(od::kInterpolationPeriod, "Interpolation time period");
  od.name_object(od::kHomingSpeeds, "Homing speeds");
}

std::uint32_t Cia402Device::validate_write(const Entry& entry, std::int64_t value) const {
  const std::uint16_t index = entry.index;
  if (index == od::kModesOfOperation && value != 0 && value != kModeCsp && value != kModeHoming)
    return sdo_abort::kValueRange;
  if (index == od::kHomingMethod && value != 0 && !homing_method_supported(static_cast<int>(value)))
    return sdo_abort::kValueRange;
  // The homing objects do not change while the drive homes.
  if ((index == od::kHomingMethod || index == od::kHomingSpeeds ||
       index == od::kHomingAcceleration || index == od::kHomeOffset) &&
      homing_mode() && homing_.status() == HomingStatus::kInProgress)
    return sdo_abort::kWrongDeviceState;
  if (index == od::kQuickStopOption && value == 4) return sdo_abort::kValueRange;
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Life cycle

void Cia402Device::boot(std::int64_t now_ns) {
  fe_outside_ = false;
  if (state_ == Cia402State::kNotReadyToSwitchOn) enter(Cia402State::kSwitchOnDisabled, now_ns);
  last_controlword_ = static_cast<std::uint16_t>(od_.get(od::kControlword, 0));
}

void Cia402Device::reset_application() {
  master_lost_latched_ = false;
  mode_change_pending_ = false;
  // The axis itself does not move, so it is held where it is.
  axis_.hold();
  home_shift_ = 0;
  homing_.reset();
  state_ = Cia402State::kNotReadyToSwitchOn;
}

// ---------------------------------------------------------------------------------------------
// Inputs

void Cia402Device::on_mode_written(std::int64_t mode, std::int64_t now_ns) {
  // Like many drives, no mode change while halted in operation enabled: the display keeps the old
  // mode until the halt is released (CANOPEN.md, failure mode 8).
  if (state_ == Cia402State::kOperationEnabled && (od_.get(od::kControlword, 0) & cw::kHalt)) {
    mode_change_pending_ = true;
    return;
  }
  const std::int64_t was = od_.get(od::kModesDisplay, 0);
  od_.set(od::kModesDisplay, 0, mode);
  if (was != mode && mode == kModeHoming) homing_.reset();
  if (was == kModeHoming && mode != kModeHoming) homing_.interrupt();
  // Into CSP where the axis stands: the next SYNC moves the demand to 0x607A from here.
  if (was != mode && mode == kModeCsp) hold_demand(now_ns);
}

void Cia402Device::on_sync(std::int64_t now_ns) {
  if (!following()) return;
  // CSP: the target takes effect now and the demand moves to it over the interpolation period.
  interp_from_mm_ = axis_.demand();
  interp_to_mm_ = counts_to_mm(od_.get(od::kTargetPosition, 0));
  interp_start_ns_ = now_ns;
}

void Cia402Device::on_controlword(std::uint16_t cw, std::int64_t now_ns, can::FrameSink& out) {
  const bool reset_edge = (cw & cw::kFaultReset) && !(last_controlword_ & cw::kFaultReset);
  const bool halt_edge = (cw & cw::kHalt) != (last_controlword_ & cw::kHalt);
  const bool start_edge = (cw & cw::kHomingStart) && !(last_controlword_ & cw::kHomingStart);
  const bool start_fell = !(cw & cw::kHomingStart) && (last_controlword_ & cw::kHomingStart);
  last_controlword_ = cw;
  if (homing_mode() && (cw & cw::kCommandBits) == cw::kEnableOperation) {
    // Homing mode: bit 4 rising starts the procedure, falling or halt interrupts it.
    if ((cw & cw::kHalt) || start_fell) {
      homing_.interrupt();
    } else if (start_edge) {
      start_homing();
    }
  }
  if (mode_change_pending_ && (!(cw & cw::kHalt) || state_ != Cia402State::kOperationEnabled)) {
    mode_change_pending_ = false;
    od_.set(od::kModesDisplay, 0, od_.get(od::kModesOfOperation, 0));
  }
  if (state_ == Cia402State::kFault) {
    // The quirk of some drives: after a lost master, only a reset communication re-arms the
    // fault reset.
    if (reset_edge && !(config_.reset_comm_needed_after_heartbeat_loss && master_lost_latched_)) {
      od_.set(od::kErrorCode, 0, 0);
      od_.set(od::kErrorRegister, 0, 0);
      emcy_.send_emcy(emcy::kNoError, out);
      axis_.hold();
      enter(Cia402State::kSwitchOnDisabled, now_ns);
    }
    return;
  }
  if (state_ == Cia402State::kFaultReactionActive || state_ == Cia402State::kNotReadyToSwitchOn) {
    return;
  }
  if (cw & cw::kFaultReset) return;  // bit 7 outside fault: no command
  const DeviceCommand command = device_command(cw);
  const Cia402State next = next_state(state_, command, od_.get(od::kQuickStopOption, 0));
  if (next == Cia402State::kQuickStopActive && state_ == Cia402State::kOperationEnabled) {
    begin_quick_stop(now_ns);
  } else if (next != state_) {
    enter(next, now_ns);
  } else if (state_ == Cia402State::kOperationEnabled && halt_edge) {
    // Halt (bit 8) in operation enabled: a stop ramp, and on release CSP from where it stopped.
    if (cw & cw::kHalt) {
      axis_.start_ramp_stop();
    } else {
      axis_.cancel_ramp();
      hold_demand(now_ns);
    }
  }
}

void Cia402Device::on_master_lost(std::int64_t now_ns, can::FrameSink& out) {
  master_lost_latched_ = true;
  const std::int64_t option = od_.get(od::kAbortConnectionOption, 0);
  if (option == 1) {
    raise_fault(emcy::kHeartbeat, now_ns, out);
  } else {
    od_.set(od::kErrorRegister, 0,
            od_.get(od::kErrorRegister, 0) | error_register_for(emcy::kHeartbeat));
    emcy_.send_emcy(emcy::kHeartbeat, out);
    const bool powered =
        state_ == Cia402State::kReadyToSwitchOn || state_ == Cia402State::kSwitchedOn ||
        state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive;
    if (powered && option == 2) {
      axis_.hold();
      enter(Cia402State::kSwitchOnDisabled, now_ns);
    } else if (powered && option == 3) {
      if (state_ == Cia402State::kOperationEnabled) {
        begin_quick_stop(now_ns);
      } else if (state_ != Cia402State::kQuickStopActive) {
        enter(Cia402State::kSwitchOnDisabled, now_ns);
      }
    }
  }
  update_feedback();
}

void Cia402Device::raise_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out) {
  if (state_ == Cia402State::kFaultReactionActive || state_ == Cia402State::kFault) return;
  od_.set(od::kErrorCode, 0, code);
  od_.set(od::kErrorRegister, 0, od_.get(od::kErrorRegister, 0) | error_register_for(code));
  emcy_.send_emcy(code, out);
  const bool moving =
      state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive;
  enter(Cia402State::kFaultReactionActive, now_ns);
  if (moving) axis_.start_ramp_stop();
}

// ---------------------------------------------------------------------------------------------
// States and the axis

void Cia402Device::enter(Cia402State next, std::int64_t now_ns) {
  if (next == Cia402State::kOperationEnabled) {
    // Start from where the axis is; the first SYNC then moves the demand to 0x607A.
    axis_.cancel_ramp();
    homing_.reset();
    hold_demand(now_ns);
  } else if (next != Cia402State::kQuickStopActive && next != Cia402State::kFaultReactionActive &&
             next != Cia402State::kFault) {
    // Power stage off: the brake holds the axis where it is.
    if (state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive) {
      axis_.hold();
    }
  }
  if (next != Cia402State::kOperationEnabled) fe_outside_ = false;
  state_ = next;
  state_since_ns_ = now_ns;
  update_feedback();
}

void Cia402Device::begin_quick_stop(std::int64_t now_ns) {
  const std::int64_t option = od_.get(od::kQuickStopOption, 0);
  if (option == 0) {
    // "Disable drive function": no ramp, straight to switch on disabled.
    axis_.hold();
    enter(Cia402State::kSwitchOnDisabled, now_ns);
    return;
  }
  enter(Cia402State::kQuickStopActive, now_ns);
  axis_.start_ramp_stop();
}

void Cia402Device::hold_demand(std::int64_t now_ns) {
  interp_from_mm_ = interp_to_mm_ = axis_.demand();
  interp_start_ns_ = now_ns;
}

bool Cia402Device::following() const {
  return state_ == Cia402State::kOperationEnabled && od_.get(od::kModesDisplay, 0) == kModeCsp &&
         (od_.get(od::kControlword, 0) & cw::kHalt) == 0;
}

bool Cia402Device::homing_mode() const {
  return state_ == Cia402State::kOperationEnabled && od_.get(od::kModesDisplay, 0) == kModeHoming;
}

void Cia402Device::start_homing() {
  const double cpm = axis_.params().counts_per_mm;
  HomingSpeeds speeds;
  speeds.to_switch_mm_s = static_cast<double>(od_.get(od::kHomingSpeeds, 1)) / cpm;
  speeds.to_zero_mm_s = static_cast<double>(od_.get(od::kHomingSpeeds, 2)) / cpm;
  speeds.acceleration_mm_s2 = static_cast<double>(od_.get(od::kHomingAcceleration, 0)) / cpm;
  axis_.cancel_ramp();
  axis_.hold();
  homing_.start(static_cast<int>(od_.get(od::kHomingMethod, 0)), speeds, config_.sensors,
                axis_.rigid_position());
  take_home();  // 35 / 37: at once
}

void Cia402Device::take_home() {
  if (homing_.status() != HomingStatus::kAttained) return;
  // The position is redefined: the home position found reads as the home offset.
  home_shift_ =
      od_.get(od::kHomeOffset, 0) -
      static_cast<std::int64_t>(std::llround(homing_.home_mm() * axis_.params().counts_per_mm));
}

std::uint16_t Cia402Device::homing_bits() const {
  // Target reached: the procedure's motion is over and the axis has settled on its demand.
  const std::uint16_t rest = homing_.at_rest() && axis_.at_rest() ? sw::kTargetReached : 0;
  switch (homing_.status()) {
    case HomingStatus::kNotStarted:
      return rest;
    case HomingStatus::kInProgress:
      return 0;
    case HomingStatus::kInterrupted:
      return rest;
    case HomingStatus::kAttained:
      return static_cast<std::uint16_t>(sw::kHomingAttained | rest);
    case HomingStatus::kError:
      return static_cast<std::uint16_t>(sw::kHomingError | rest);
  }
  return 0;
}

double Cia402Device::counts_to_mm(std::int64_t counts) const {
  return static_cast<double>(counts - faults_.position_offset - home_shift_) /
         axis_.params().counts_per_mm;
}

// ---------------------------------------------------------------------------------------------
// Feedback and the sub-step

std::uint16_t Cia402Device::statusword() const {
  std::uint16_t bits = state_bits(state_);
  bits |= sw::kRemote;  // the drive obeys the controlword
  if (homing_mode()) return static_cast<std::uint16_t>(bits | homing_bits());
  if (following()) bits |= sw::kFollowsTarget;
  if (fe_outside_) bits |= sw::kFollowingError;
  return bits;
}

void Cia402Device::update_feedback() {
  const double cpm = axis_.params().counts_per_mm;
  const double counts = std::round((axis_.measured_position() + slipped_mm_) * cpm) +
                        static_cast<double>(faults_.position_offset + home_shift_);
  const double lim = std::numeric_limits<std::int32_t>::max();
  const std::int64_t actual = static_cast<std::int64_t>(std::clamp(counts, -lim, lim));
  od_.set(od::kPositionActual, 0, actual);
  const std::int64_t reference = following()
                                     ? od_.get(od::kTargetPosition, 0)
                                     : static_cast<std::int64_t>(std::round(axis_.demand() * cpm)) +
                                           faults_.position_offset + home_shift_;
  od_.set(od::kFollowingErrorActual, 0,
          std::clamp<std::int64_t>(reference - actual, INT32_MIN, INT32_MAX));
  od_.set(od::kStatusword, 0, statusword());
}

void Cia402Device::step(std::int64_t t_ns, can::FrameSink& out) {
  const double dt = static_cast<double>(axis_.params().substep_ns) * 1e-9;
  if (following() && !axis_.ramping()) {
    const std::int64_t units = od_.get(od::kInterpolationPeriod, 1);
    const double period =
        static_cast<double>(units) * std::pow(10.0, od_.get(od::kInterpolationPeriod, 2));
    const double elapsed = static_cast<double>(t_ns - interp_start_ns_) * 1e-9;
    const double frac = period > 0 ? std::clamp(elapsed / period, 0.0, 1.0) : 1.0;
    axis_.set_demand(interp_from_mm_ + (interp_to_mm_ - interp_from_mm_) * frac);
  }
  if (homing_mode() && !(homing_.status() != HomingStatus::kInProgress && homing_.at_rest())) {
    const HomingStatus before = homing_.status();
    axis_.set_demand(homing_.step(axis_.rigid_position(), dt));
    if (before == HomingStatus::kInProgress) take_home();
  }
  axis_.step(dt);
  if (state_ == Cia402State::kOperationEnabled) slipped_mm_ += faults_.slip_mm_per_s * dt;

  if (state_ == Cia402State::kQuickStopActive && axis_.at_rest() &&
      od_.get(od::kQuickStopOption, 0) <= 4) {
    enter(Cia402State::kSwitchOnDisabled, t_ns);
  }
  if (state_ == Cia402State::kFaultReactionActive &&
      t_ns - state_since_ns_ >= config_.fault_reaction_ns) {
    enter(Cia402State::kFault, t_ns);
  }
  update_feedback();

  // Following error supervision (0x6065 = 0xFFFFFFFF switches it off).
  if (state_ == Cia402State::kOperationEnabled) {
    const std::int64_t window = od_.get(od::kFollowingErrorWindow, 0);
    const std::int64_t fe = od_.get(od::kFollowingErrorActual, 0);
    if (window != kU32Max && std::abs(fe) > window) {
      if (!fe_outside_) {
        fe_outside_ = true;
        fe_since_ns_ = t_ns;
      } else if (t_ns - fe_since_ns_ > od_.get(od::kFollowingErrorTimeout, 0) * kMsNs) {
        raise_fault(emcy::kFollowingError, t_ns, out);
      }
    } else {
      fe_outside_ = false;
    }
    update_feedback();
  }
}

std::int64_t Cia402Device::next_deadline_ns(std::int64_t model_ns, bool watch_each_ms) const {
  std::int64_t t = std::numeric_limits<std::int64_t>::max();
  if (state_ == Cia402State::kFaultReactionActive) {
    t = std::min(t, state_since_ns_ + config_.fault_reaction_ns);
  }
  if (state_ == Cia402State::kQuickStopActive || axis_.ramping() || fe_outside_ ||
      (homing_mode() && !(homing_.at_rest() && axis_.at_rest()))) {
    // A stop ramp ending or a following error timing out: watched at the model's own step.
    t = std::min(t, model_ns + axis_.params().substep_ns);
  } else if (state_ == Cia402State::kOperationEnabled || watch_each_ms) {
    // The axis may still be moving towards its last target (and the caller may want a look
    // every millisecond): supervise at 1 ms at least.
    t = std::min(t, model_ns + kMsNs);
  }
  return t;
}

}  // namespace gantry::sim
