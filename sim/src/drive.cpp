#include "gantry/sim/drive.hpp"

#include <algorithm>
#include <limits>

namespace gantry::sim {

namespace {

namespace od = canopen::od;
namespace sdo = canopen::sdo;

using DT = DataType;
using A = Access;

constexpr std::int64_t kU32Max = 0xFFFFFFFFll;

// 0x1000: CiA 402 (profile 0x0192), servo drive (type 0x02 in bits 16..23).
constexpr std::int64_t kDeviceTypeServoDrive = 0x00020192;

// The communication profile area of the dictionary: what an NMT reset communication restores.
constexpr std::uint16_t kCommunicationFirst = 0x1000;
constexpr std::uint16_t kCommunicationLast = 0x1FFF;

}  // namespace

Drive::Drive(const DriveConfig& config)
    : config_(config), axis_(config.axis), record_(config.record_capacity) {
  build_dictionary();
  delayed_.reserve(16);
  device_.update_feedback();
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
  Cia402Device::add_objects(od);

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
  od.name_object(kVendorParameters, "Vendor parameters");
}

// ---------------------------------------------------------------------------------------------
// Entry points

void Drive::start(std::int64_t now_ns, can::FrameSink& out) {
  started_ = true;
  model_time_ns_ = now_ns;
  device_.power_up();
  boot(now_ns, out);
}

void Drive::power_on(std::int64_t now_ns, can::FrameSink& out) {
  od_.restore_defaults(0x0000, 0xFFFF);
  device_.power_up();
  start(now_ns, out);
}

void Drive::boot(std::int64_t now_ns, can::FrameSink& out) {
  sdo_.abort_transfers();
  pdo_.reset();
  delayed_.clear();
  // The drive's own initialisation ends in switch on disabled (CiA 402 transitions 0 and 1).
  device_.boot(now_ns);
  nmt_.boot(now_ns, wire(out));
  device_.update_feedback();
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
  // Event-driven TPDOs look for changes every millisecond.
  t = std::min(t, device_.next_deadline_ns(model_time_ns_, nmt_.state() == NmtState::kOperational &&
                                                               pdo_.any_event_tpdo()));
  return t;
}

void Drive::inject_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out) {
  advance(now_ns, out);
  device_.raise_fault(code, now_ns, out);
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
      // Reset node: the application restarts too (the homing is gone); the axis itself does not
      // move, so it is held where it is and the drive comes back in switch on disabled.
      od_.restore_defaults(0x0000, 0xFFFF);
      device_.reset_application();
      boot(now_ns, out);
      break;
    case NmtCommand::kResetCommunication:
      device_.reset_communication();
      od_.restore_defaults(kCommunicationFirst, kCommunicationLast);
      boot(now_ns, out);
      break;
  }
}

// ---------------------------------------------------------------------------------------------
// SYNC and PDOs

void Drive::on_sync(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out) {
  ++sync_count_;
  if (nmt_.state() != NmtState::kOperational) return;
  // Inputs are sampled at the instant of the SYNC, before this cycle's outputs act: the master
  // sees the effect of a controlword one cycle later, as with a real drive.
  device_.update_feedback();
  pdo_.transmit_sync(frame.len >= 1 ? frame.data[0] : 0, now_ns, tpdo_wire(out));
  const std::int32_t actual_at_sync = actual_position();
  pdo_.apply_received(true, *this, now_ns, out);
  device_.on_sync(now_ns);
  if (target_fresh_) {
    SetpointSample s;
    s.node = config_.node_id;
    s.sync_count = sync_count_;
    s.time_ns = now_ns;
    s.target = target_position();
    s.actual = actual_at_sync;
    s.followed = device_.following();
    record_.add(s);
    target_fresh_ = false;
  }
  device_.update_feedback();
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
  return device_.validate_write(entry, value);
}

void Drive::store(Entry& entry, std::int64_t value, std::int64_t now_ns, can::FrameSink& out) {
  entry.value = value;
  switch (entry.index) {
    case od::kControlword:
      device_.on_controlword(static_cast<std::uint16_t>(value), now_ns, out);
      break;
    case od::kModesOfOperation:
      device_.on_mode_written(value, now_ns);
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
  device_.update_feedback();
}

// ---------------------------------------------------------------------------------------------
// Observation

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

void Drive::substep(std::int64_t t_ns, can::FrameSink& out) {
  device_.step(t_ns, out);

  if (nmt_.state() == NmtState::kOperational) pdo_.transmit_events(t_ns, tpdo_wire(out));

  nmt_.produce(t_ns, !faults_.heartbeat_stopped, wire(out));
  if (nmt_.master_lost(t_ns)) {
    device_.on_master_lost(t_ns, out);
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
