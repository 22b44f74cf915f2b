#include "gantry/sim/drive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gantry::sim {

namespace {

namespace od = canopen::od;
namespace sdo = canopen::sdo;

using DT = DataType;
using A = Access;

constexpr std::int64_t kMsNs = 1'000'000;
namespace cw = canopen::controlword;
namespace sw = canopen::statusword;
namespace er = canopen::error_register;

constexpr std::int64_t kU32Max = 0xFFFFFFFFll;

constexpr std::int8_t kModeCsp = canopen::kModeCyclicSynchronousPosition;
constexpr std::int8_t kModeHoming = canopen::kModeHoming;

// 0x1000: CiA 402 (profile 0x0192), servo drive (type 0x02 in bits 16..23).
constexpr std::int64_t kDeviceTypeServoDrive = 0x00020192;

// The communication profile area of the dictionary: what an NMT reset communication restores.
constexpr std::uint16_t kCommunicationFirst = 0x1000;
constexpr std::uint16_t kCommunicationLast = 0x1FFF;

// EMCY error code classes (the high byte, CiA 301 table 21): communication 0x81xx, protocol
// 0x82xx, and CiA 402's monitoring of the motion 0x86xx.
constexpr std::uint16_t kEmcyClassMask = 0xFF00;
constexpr std::uint16_t kEmcyCommunication = 0x8100;
constexpr std::uint16_t kEmcyProtocol = 0x8200;
constexpr std::uint16_t kEmcyDeviceProfile = 0x8600;

// Error register (0x1001) bits for an error code: generic always, communication for the
// communication and protocol classes, device profile specific for CiA 402's motion codes.
std::uint8_t error_register_for(std::uint16_t code) {
  if (code == 0) return 0;
  std::uint8_t reg = er::kGeneric;
  const std::uint16_t cls = code & kEmcyClassMask;
  if (cls == kEmcyCommunication || cls == kEmcyProtocol) reg |= er::kCommunication;
  if (cls == kEmcyDeviceProfile) reg |= er::kDeviceProfile;
  return reg;
}

}  // namespace

Drive::Drive(const DriveConfig& config)
    : config_(config), axis_(config.axis), record_(config.record_capacity) {
  build_dictionary();
  delayed_.reserve(16);
  update_feedback();
}

void Drive::build_dictionary() {
  const std::uint32_t id = config_.node_id;
  auto& od = od_;
  // Communication profile (CiA 301).
  od.add(od::kDeviceType, 0, DT::kU32, A::kConst, kDeviceTypeServoDrive, 0, kU32Max, kNoPdo,
         "device type");
  od.add(od::kErrorRegister, 0, DT::kU8, A::kReadOnly, 0, 0, 0xFF, kTpdo, "error register");
  od.add_string(od::kManufacturerDeviceName, 0, config_.device_name, "manufacturer device name");
  od.add(od::kConsumerHeartbeatTime, 0, DT::kU8, A::kConst, 1, 0, 0xFF, kNoPdo,
         "consumer heartbeat: entries");
  // Bits 24..31 are reserved, hence the range: (node << 16) | ms.
  od.add(od::kConsumerHeartbeatTime, 1, DT::kU32, A::kReadWrite, 0, 0, 0x00FFFFFF, kNoPdo,
         "consumer heartbeat time");
  od.add(od::kProducerHeartbeatTime, 0, DT::kU16, A::kReadWrite, 0, 0, 0xFFFF, kNoPdo,
         "producer heartbeat time");
  od.add(od::kIdentity, 0, DT::kU8, A::kConst, 4, 0, 0xFF, kNoPdo, "identity: entries");
  od.add(od::kIdentity, 1, DT::kU32, A::kConst, config_.vendor_id, 0, kU32Max, kNoPdo, "vendor id");
  od.add(od::kIdentity, 2, DT::kU32, A::kConst, config_.product_code, 0, kU32Max, kNoPdo,
         "product");
  od.add(od::kIdentity, 3, DT::kU32, A::kConst, config_.revision, 0, kU32Max, kNoPdo, "revision");
  od.add(od::kIdentity, 4, DT::kU32, A::kConst, 0x51A00000u + id, 0, kU32Max, kNoPdo,
         "serial number");
  od.add(od::kSyncCounterOverflow, 0, DT::kU8, A::kReadWrite, 0, 0, 240, kNoPdo,
         "sync counter overflow");

  Pdo::add_objects(od, config_.node_id);

  // Device profile (CiA 402).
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

  // A manufacturer object, as real drives have for their motor and tuning: nothing here reads
  // it, but a master's vendor writes ([[drives.<node>.sdo]]) land in it and can be checked.
  od.add(kVendorParameters, 0, DT::kU8, A::kConst, 3, 0, 0xFF, kNoPdo,
         "vendor parameters: entries");
  od.add(kVendorParameters, 1, DT::kU8, A::kReadWrite, 4, 1, 64, kNoPdo, "motor pole pairs");
  od.add(kVendorParameters, 2, DT::kU32, A::kReadWrite, 3000, 0, 20000, kNoPdo,
         "motor current limit (mA)");
  od.add(kVendorParameters, 3, DT::kI16, A::kReadWrite, 0, -3600, 3600, kNoPdo,
         "commutation offset (0.1 deg)");

  // Names of the objects with sub-entries, for the EDS (sim/eds_export.hpp).
  od.name_object(od::kConsumerHeartbeatTime, "Consumer heartbeat time");
  od.name_object(od::kIdentity, "Identity object");
  od.name_object(od::kInterpolationPeriod, "Interpolation time period");
  od.name_object(kVendorParameters, "Vendor parameters");
  od.name_object(od::kHomingSpeeds, "Homing speeds");
}

// ---------------------------------------------------------------------------------------------
// Entry points

void Drive::start(std::int64_t now_ns, can::FrameSink& out) {
  started_ = true;
  model_time_ns_ = now_ns;
  state_ = Cia402State::kNotReadyToSwitchOn;
  boot(now_ns, out);
}

void Drive::power_on(std::int64_t now_ns, can::FrameSink& out) {
  od_.restore_defaults(0x0000, 0xFFFF);
  state_ = Cia402State::kNotReadyToSwitchOn;
  start(now_ns, out);
}

void Drive::boot(std::int64_t now_ns, can::FrameSink& out) {
  sdo_.abort_transfers();
  pdo_.reset();
  delayed_.clear();
  fe_outside_ = false;
  // The drive's own initialisation ends in switch on disabled (CiA 402 transitions 0 and 1).
  if (state_ == Cia402State::kNotReadyToSwitchOn) enter(Cia402State::kSwitchOnDisabled, now_ns);
  last_controlword_ = static_cast<std::uint16_t>(od_.get(od::kControlword, 0));
  nmt_.boot(now_ns, wire(out));
  update_feedback();
}

void Drive::handle(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out) {
  if (!started_ || frame.rtr) return;
  advance(now_ns, out);
  const std::uint32_t id = frame.id;
  if (id == canopen::kCobNmt) {
    on_nmt(frame, now_ns, out);
    return;
  }
  if (canopen::function_code(id) == canopen::kCobHeartbeat && canopen::node_of(id) != 0) {
    // Error control works in every NMT state, stopped included.
    nmt_.on_heartbeat(canopen::node_of(id), now_ns);
    return;
  }
  if (nmt_.state() == NmtState::kStopped) {
    // Counted even here, so the record's SYNC numbers stay those of the bus.
    if (id == canopen::kCobSync) ++sync_count_;
    return;
  }
  if (id == canopen::kCobSync) {
    on_sync(frame, now_ns, out);
  } else if (id == canopen::kCobSdoRequest + config_.node_id) {
    on_sdo(frame, now_ns, out);
  } else {
    on_rpdo(frame, out);
    // Event-driven RPDOs act on arrival; let their effects show at once.
    pdo_.apply_received(false, *this, now_ns, out);
  }
}

void Drive::advance(std::int64_t now_ns, can::FrameSink& out) {
  if (!started_) return;
  const std::int64_t dt = config_.axis.substep_ns;
  while (model_time_ns_ + dt <= now_ns) {
    model_time_ns_ += dt;
    substep(model_time_ns_, out);
  }
}

std::int64_t Drive::next_deadline_ns() const {
  std::int64_t t = std::numeric_limits<std::int64_t>::max();
  if (!started_) return t;
  const std::int64_t step = config_.axis.substep_ns;
  t = std::min(t, nmt_.next_deadline_ns(!faults_.heartbeat_stopped, step));
  for (const DelayedFrame& d : delayed_) t = std::min(t, d.due_ns);
  if (state_ == Cia402State::kFaultReactionActive) {
    t = std::min(t, state_since_ns_ + config_.fault_reaction_ns);
  }
  if (state_ == Cia402State::kQuickStopActive || axis_.ramping() || fe_outside_ ||
      (homing_mode() && !(homing_.at_rest() && axis_.at_rest()))) {
    // A stop ramp ending or a following error timing out: watched at the model's own step.
    t = std::min(t, model_time_ns_ + step);
  } else if (state_ == Cia402State::kOperationEnabled ||
             (nmt_.state() == NmtState::kOperational && pdo_.any_event_tpdo())) {
    // The axis may still be moving towards its last target, and event-driven TPDOs look for
    // changes every millisecond: supervise at 1 ms at least.
    t = std::min(t, model_time_ns_ + kMsNs);
  }
  return t;
}

void Drive::inject_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out) {
  advance(now_ns, out);
  raise_fault(code, now_ns, out);
}

// ---------------------------------------------------------------------------------------------
// Output

can::FrameSink& Drive::nowhere() {
  static NullSink nothing;
  return nothing;
}

can::FrameSink& Drive::wire(can::FrameSink& out) { return faults_.silent ? nowhere() : out; }

can::FrameSink& Drive::tpdo_wire(can::FrameSink& out) {
  return faults_.tpdo_dropped ? nowhere() : wire(out);
}

void Drive::send(const can::Frame& frame, can::FrameSink& out) { wire(out).push(frame); }

void Drive::send_emcy(std::uint16_t code, can::FrameSink& out) {
  // EMCY is an object of pre-operational and operational only.
  if (nmt_.state() != NmtState::kPreOperational && nmt_.state() != NmtState::kOperational) return;
  can::Frame f;
  f.id = canopen::kCobEmcy + config_.node_id;
  f.len = 8;
  can::put_u16(&f.data[0], code);
  f.data[2] = static_cast<std::uint8_t>(od_.get(od::kErrorRegister, 0));
  send(f, out);
}

// ---------------------------------------------------------------------------------------------
// NMT, heartbeat

void Drive::on_nmt(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out) {
  const std::optional<NmtCommand> command = nmt_.on_command(frame);
  if (!command) return;
  switch (*command) {
    case NmtCommand::kStart:
      pdo_.restart_tpdos();
      break;
    case NmtCommand::kStop:
      sdo_.abort_transfers();
      break;
    case NmtCommand::kEnterPreOperational:
      break;
    case NmtCommand::kResetNode:
      master_lost_latched_ = false;
      mode_change_pending_ = false;
      // Reset node: the application restarts too; the axis itself does not move, so it is held
      // where it is and the drive comes back in switch on disabled.
      od_.restore_defaults(0x0000, 0xFFFF);
      axis_.hold();
      home_shift_ = 0;  // the application restarts: the homing is gone
      homing_.reset();
      state_ = Cia402State::kNotReadyToSwitchOn;
      boot(now_ns, out);
      break;
    case NmtCommand::kResetCommunication:
      master_lost_latched_ = false;
      od_.restore_defaults(kCommunicationFirst, kCommunicationLast);
      boot(now_ns, out);
      break;
  }
}

void Drive::on_master_lost(std::int64_t now_ns, can::FrameSink& out) {
  master_lost_latched_ = true;
  const std::int64_t option = od_.get(od::kAbortConnectionOption, 0);
  if (option == 1) {
    raise_fault(emcy::kHeartbeat, now_ns, out);
    return;
  }
  od_.set(od::kErrorRegister, 0,
          od_.get(od::kErrorRegister, 0) | error_register_for(emcy::kHeartbeat));
  send_emcy(emcy::kHeartbeat, out);
  const bool powered =
      state_ == Cia402State::kReadyToSwitchOn || state_ == Cia402State::kSwitchedOn ||
      state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive;
  if (!powered) return;
  if (option == 2) {
    axis_.hold();
    enter(Cia402State::kSwitchOnDisabled, now_ns);
  } else if (option == 3) {
    if (state_ == Cia402State::kOperationEnabled) {
      begin_quick_stop(now_ns);
    } else if (state_ != Cia402State::kQuickStopActive) {
      enter(Cia402State::kSwitchOnDisabled, now_ns);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// SYNC and PDOs

void Drive::on_sync(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out) {
  ++sync_count_;
  if (nmt_.state() != NmtState::kOperational) return;
  // Inputs are sampled at the instant of the SYNC, before this cycle's outputs act: the master
  // sees the effect of a controlword one cycle later, as with a real drive.
  update_feedback();
  pdo_.transmit_sync(frame.len >= 1 ? frame.data[0] : 0, now_ns, tpdo_wire(out));
  const std::int32_t actual_at_sync = actual_position();
  pdo_.apply_received(true, *this, now_ns, out);
  if (following()) {
    // CSP: the target takes effect now and the demand moves to it over the interpolation period.
    interp_from_mm_ = axis_.demand();
    interp_to_mm_ = counts_to_mm(od_.get(od::kTargetPosition, 0));
    interp_start_ns_ = now_ns;
  }
  if (target_fresh_) {
    SetpointSample s;
    s.node = config_.node_id;
    s.sync_count = sync_count_;
    s.time_ns = now_ns;
    s.target = target_position();
    s.actual = actual_at_sync;
    s.followed = following();
    record_.add(s);
    target_fresh_ = false;
  }
  update_feedback();
}

void Drive::on_rpdo(const can::Frame& frame, can::FrameSink& out) {
  if (pdo_.receive(frame, nmt_.state() == NmtState::kOperational) == Pdo::Received::kTooShort) {
    send_emcy(emcy::kPdoLength, out);  // too short for its mapping: not processed, and reported
  }
}

// ---------------------------------------------------------------------------------------------
// SDO: the server answers, the drive sends (or holds back, fault injection) the reply

void Drive::sdo_reply(const can::Frame& reply, std::int64_t now_ns, can::FrameSink& out) {
  if (faults_.sdo_delay_ns > 0) {
    delayed_.push_back({now_ns + faults_.sdo_delay_ns, reply});
  } else {
    send(reply, out);
  }
}

void Drive::on_sdo(const can::Frame& req, std::int64_t now_ns, can::FrameSink& out) {
  if (const auto reply = sdo_.on_request(req, faults_.sdo_abort_code, now_ns, out)) {
    sdo_reply(*reply, now_ns, out);
  }
}

std::uint32_t Drive::validate_write(const Entry& entry, std::int64_t value) const {
  const std::uint16_t index = entry.index;
  if (Pdo::is_pdo_object(index)) {
    return pdo_.validate_write(entry, value, nmt_.state() == NmtState::kOperational);
  }
  if (index == od::kSyncCounterOverflow && value == 1) return sdo_abort::kValueRange;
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

void Drive::store(Entry& entry, std::int64_t value, std::int64_t now_ns, can::FrameSink& out) {
  entry.value = value;
  switch (entry.index) {
    case od::kControlword:
      on_controlword(static_cast<std::uint16_t>(value), now_ns, out);
      break;
    case od::kModesOfOperation:
      // Like many drives, no mode change while halted in operation enabled: the display keeps
      // the old mode until the halt is released (CANOPEN.md, failure mode 8).
      if (state_ == Cia402State::kOperationEnabled && (od_.get(od::kControlword, 0) & cw::kHalt)) {
        mode_change_pending_ = true;
      } else {
        const std::int64_t was = od_.get(od::kModesDisplay, 0);
        od_.set(od::kModesDisplay, 0, value);
        if (was != value && value == kModeHoming) homing_.reset();
        if (was == kModeHoming && value != kModeHoming) homing_.interrupt();
        if (was != value && value == kModeCsp) {
          // Into CSP where the axis stands: the next SYNC moves the demand to 0x607A from here.
          interp_from_mm_ = interp_to_mm_ = axis_.demand();
          interp_start_ns_ = now_ns;
        }
      }
      break;
    case od::kTargetPosition:
      target_fresh_ = true;
      break;
    case od::kProducerHeartbeatTime:
      nmt_.producer_time_written(now_ns);
      break;
    case od::kConsumerHeartbeatTime:
      nmt_.consumer_time_written();
      break;
    default:
      pdo_.stored(entry);
      break;
  }
  update_feedback();
}

// ---------------------------------------------------------------------------------------------
// CiA 402 state machine and the axis

bool Drive::homing_mode() const {
  return state_ == Cia402State::kOperationEnabled && od_.get(od::kModesDisplay, 0) == kModeHoming;
}

void Drive::start_homing() {
  const double cpm = config_.axis.counts_per_mm;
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

void Drive::take_home() {
  if (homing_.status() != HomingStatus::kAttained) return;
  // The position is redefined: the home position found reads as the home offset.
  home_shift_ =
      od_.get(od::kHomeOffset, 0) -
      static_cast<std::int64_t>(std::llround(homing_.home_mm() * config_.axis.counts_per_mm));
}

std::uint16_t Drive::homing_bits() const {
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

bool Drive::following() const {
  return state_ == Cia402State::kOperationEnabled && od_.get(od::kModesDisplay, 0) == kModeCsp &&
         (od_.get(od::kControlword, 0) & cw::kHalt) == 0;
}

void Drive::enter(Cia402State next, std::int64_t now_ns) {
  if (next == Cia402State::kOperationEnabled) {
    // Start from where the axis is; the first SYNC then moves the demand to 0x607A.
    axis_.cancel_ramp();
    homing_.reset();
    interp_from_mm_ = interp_to_mm_ = axis_.demand();
    interp_start_ns_ = now_ns;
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

void Drive::begin_quick_stop(std::int64_t now_ns) {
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

void Drive::raise_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out) {
  if (state_ == Cia402State::kFaultReactionActive || state_ == Cia402State::kFault) return;
  od_.set(od::kErrorCode, 0, code);
  od_.set(od::kErrorRegister, 0, od_.get(od::kErrorRegister, 0) | error_register_for(code));
  send_emcy(code, out);
  const bool moving =
      state_ == Cia402State::kOperationEnabled || state_ == Cia402State::kQuickStopActive;
  enter(Cia402State::kFaultReactionActive, now_ns);
  if (moving) axis_.start_ramp_stop();
}

void Drive::on_controlword(std::uint16_t cw, std::int64_t now_ns, can::FrameSink& out) {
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
      send_emcy(emcy::kNoError, out);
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
      interp_from_mm_ = interp_to_mm_ = axis_.demand();
      interp_start_ns_ = now_ns;
    }
  }
}

double Drive::counts_to_mm(std::int64_t counts) const {
  return static_cast<double>(counts - faults_.position_offset - home_shift_) /
         config_.axis.counts_per_mm;
}

std::int32_t Drive::actual_position() const {
  return static_cast<std::int32_t>(od_.get(od::kPositionActual, 0));
}
std::int32_t Drive::target_position() const {
  return static_cast<std::int32_t>(od_.get(od::kTargetPosition, 0));
}
std::int32_t Drive::following_error() const {
  return static_cast<std::int32_t>(od_.get(od::kFollowingErrorActual, 0));
}
std::uint16_t Drive::error_code() const {
  return static_cast<std::uint16_t>(od_.get(od::kErrorCode, 0));
}

std::uint16_t Drive::statusword() const {
  std::uint16_t bits = state_bits(state_);
  bits |= sw::kRemote;  // the drive obeys the controlword
  if (homing_mode()) return static_cast<std::uint16_t>(bits | homing_bits());
  if (following()) bits |= sw::kFollowsTarget;
  if (fe_outside_) bits |= sw::kFollowingError;
  return bits;
}

void Drive::update_feedback() {
  const double counts =
      std::round((axis_.measured_position() + slipped_mm_) * config_.axis.counts_per_mm) +
      static_cast<double>(faults_.position_offset + home_shift_);
  const double lim = std::numeric_limits<std::int32_t>::max();
  const std::int64_t actual = static_cast<std::int64_t>(std::clamp(counts, -lim, lim));
  od_.set(od::kPositionActual, 0, actual);
  const std::int64_t reference =
      following()
          ? od_.get(od::kTargetPosition, 0)
          : static_cast<std::int64_t>(std::round(axis_.demand() * config_.axis.counts_per_mm)) +
                faults_.position_offset + home_shift_;
  od_.set(od::kFollowingErrorActual, 0,
          std::clamp<std::int64_t>(reference - actual, INT32_MIN, INT32_MAX));
  od_.set(od::kStatusword, 0, statusword());
}

void Drive::substep(std::int64_t t_ns, can::FrameSink& out) {
  const double dt = static_cast<double>(config_.axis.substep_ns) * 1e-9;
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

  if (nmt_.state() == NmtState::kOperational) pdo_.transmit_events(t_ns, tpdo_wire(out));

  nmt_.produce(t_ns, !faults_.heartbeat_stopped, wire(out));
  if (nmt_.master_lost(t_ns)) {
    on_master_lost(t_ns, out);
    update_feedback();
  }

  // SDO replies held back by fault injection.
  if (!delayed_.empty()) {
    auto due = [t_ns](const DelayedFrame& d) { return d.due_ns <= t_ns; };
    for (const DelayedFrame& d : delayed_) {
      if (due(d)) send(d.frame, out);
    }
    delayed_.erase(std::remove_if(delayed_.begin(), delayed_.end(), due), delayed_.end());
  }
}

}  // namespace gantry::sim
