#include "gantry/canopen/master.hpp"

#include <algorithm>
#include <cstdlib>
#include <utility>

#include "gantry/canopen/cob_id.hpp"
#include "gantry/canopen/pdo.hpp"

namespace gantry::canopen {

Status validate(const MasterConfig& c) {
  const auto bad = [](std::string why) { return Status{ErrorCode::kBadInput, std::move(why)}; };
  if (!is_valid_node_id(c.node_id)) return bad("master node id must be 1..127");
  if (c.drives.empty()) return bad("no drives configured");
  if (c.drives.size() > kMaxDrives) {
    return bad("more than " + std::to_string(kMaxDrives) + " drives");
  }
  if (c.cycle_period_us == 0) return bad("cycle period must be > 0");
  if (!interpolation_period(c.cycle_period_us)) {
    return bad("cycle period " + std::to_string(c.cycle_period_us) +
               " us cannot be expressed in 0x60C2 (at most 255 units of a power of ten)");
  }
  if (c.sync_counter_overflow == 1 || c.sync_counter_overflow > 240) {
    return bad("SYNC counter overflow must be 0 or 2..240");
  }
  if (c.heartbeat_period_ms == 0) return bad("master heartbeat period must be > 0");
  if (c.max_missed_tpdo < 1) return bad("max_missed_tpdo must be >= 1");
  if (c.boot_retry_initial_ns < 0 || c.boot_retry_max_ns < c.boot_retry_initial_ns) {
    return bad("boot retry: the first wait must be >= 0 and the longest at least the first");
  }
  std::array<bool, 128> seen{};
  for (const auto& d : c.drives) {
    if (!is_valid_node_id(d.node_id)) return bad("drive node id must be 1..127");
    if (d.node_id == c.node_id) {
      return bad("drive node id " + std::to_string(d.node_id) + " equals the master's");
    }
    if (seen[d.node_id]) return bad("drive node id " + std::to_string(d.node_id) + " used twice");
    seen[d.node_id] = true;
    // The drive must not declare the master lost between two of its heartbeats.
    if (d.master_heartbeat_timeout_ms <= c.heartbeat_period_ms) {
      return bad("node " + std::to_string(d.node_id) + ": master heartbeat timeout (0x1016) of " +
                 std::to_string(d.master_heartbeat_timeout_ms) +
                 " ms must exceed the master heartbeat period of " +
                 std::to_string(c.heartbeat_period_ms) + " ms");
    }
    if (d.producer_heartbeat_ms == 0 ||
        std::int64_t{d.producer_heartbeat_ms} * 1'000'000 >= c.drive_heartbeat_timeout_ns) {
      return bad("node " + std::to_string(d.node_id) +
                 ": drive heartbeat period (0x1017) must be > 0 and below the master's timeout");
    }
    for (const auto& v : d.vendor_writes) {
      if (v.size != 1 && v.size != 2 && v.size != 4) {
        return bad("node " + std::to_string(d.node_id) + ": a vendor write has size " +
                   std::to_string(v.size) + " (1, 2 or 4 bytes)");
      }
    }
  }
  return Status::ok();
}

namespace {
DriveSetup with_master_values(DriveSetup s, const MasterConfig& c) {
  s.cycle_period_us = c.cycle_period_us;
  s.master_node_id = c.node_id;
  return s;
}
}  // namespace

Master::Drive::Drive(const DriveSetup& setup, const MasterConfig& config)
    : node(setup.node_id),
      boot(with_master_values(setup, config)),
      heartbeat({setup.node_id, config.drive_heartbeat_timeout_ns, config.boot_timeout_ns}),
      emcy(setup.node_id),
      cia402(setup.node_id, config.cia402),
      homing_setup(setup.homing),
      homing(setup.node_id),
      max_step(setup.max_target_step_counts > 0 ? setup.max_target_step_counts
                                                : config.max_target_step_counts) {}

Master::Master(const MasterConfig& config)
    : config_(config),
      sdo_(config.sdo),
      sync_({std::int64_t{config.cycle_period_us} * 1000, config.sync_counter_overflow}),
      heartbeat_({config.node_id, std::int64_t{config.heartbeat_period_ms} * 1'000'000,
                  NmtState::kOperational}) {
  by_node_.fill(-1);
  const std::size_t n = config.drives.size() < kMaxDrives ? config.drives.size() : kMaxDrives;
  drives_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    drives_.push_back(std::make_unique<Drive>(config.drives[i], config_));
    const std::uint8_t node = config.drives[i].node_id;
    if (node < 128) by_node_[node] = static_cast<std::int8_t>(i);
  }
}

void Master::start(std::int64_t now) {
  heartbeat_.start(now);
  for (auto& d : drives_) {
    d->heartbeat.start(now);
    d->boot.start(now);
    d->pdo_active = false;
    d->lost = false;
    d->boot_reported = false;
    d->missing = false;
  }
}

void Master::restart_drive(std::size_t i, std::int64_t now, can::FrameSink& out,
                           bool reset_communication) {
  Drive& d = *drives_[i];
  cancel_homing(d, "the drive was restarted", now);
  sdo_.cancel(d.node, now, &out);
  d.pdo_active = false;
  d.silent = false;
  d.target_valid = false;
  d.cia402.invalidate_feedback(now, events_);
  if (reset_communication) {
    d.heartbeat.expect_boot_up();
    out.push(make_nmt_command(NmtCommand::kResetCommunication, d.node));
  }
  d.heartbeat.start(now);
  d.boot.start(now);
  d.boot_reported = false;
  d.lost = false;
  bus_off_ = false;
}

void Master::on_bus_off(std::int64_t now) {
  sync_.stop();
  if (!bus_off_) events_.push({EventKind::kBusOff, 0, 0, 0, now});
  bus_off_ = true;
  for (auto& d : drives_) {
    cancel_homing(*d, "bus-off", now);
    d->pdo_active = false;
    d->lost = true;
    d->target_valid = false;
    d->cia402.invalidate_feedback(now, events_);
  }
}

void Master::on_frame(const can::Frame& frame, std::int64_t now, can::FrameSink& out) {
  if (frame.rtr) return;
  const std::uint32_t fc = function_code(frame.id);
  const std::uint8_t node = node_of(frame.id);
  if (fc == kCobSdoResponse) {
    sdo_.on_frame(frame, now, out);
    return;
  }
  if (node == 0 || by_node_[node] < 0) return;
  Drive& d = *drives_[static_cast<std::size_t>(by_node_[node])];

  if (fc == kCobTpdo[0]) {
    const auto fb = parse_tpdo1(frame, node);
    if (!fb || d.lost) return;
    d.cia402.on_feedback(*fb, now, events_);
    d.homing.on_feedback();
    d.syncs_since_tpdo = 0;
    if (d.silent) {
      d.silent = false;
      events_.push({EventKind::kTpdoRecovered, node, 0, 0, now});
    }
  } else if (fc == kCobHeartbeat) {
    if (d.missing) {
      // Heard again: its boot starts now rather than at the end of the back-off; a boot-up
      // restarts one that is running (the drive has just forgotten what it was told). A drive
      // that answered and refused its boot waits for the back-off, or its next boot-up.
      const bool boot_up = frame.len >= 1 && (frame.data[0] & kHeartbeatStateMask) == 0;
      const bool refused = d.boot.phase() == BootPhase::kFailed &&
                           d.boot.failure_abort_code() != sdo_abort::kTimeout;
      if ((d.boot.phase() != BootPhase::kRunning && !refused) || boot_up) {
        sdo_.cancel(d.node, now, &out);
        retry_boot(d, now);
      }
    }
    d.heartbeat.on_frame(frame, now, events_);
    // A boot-up after the drive was configured means its configuration is gone (defaults again):
    // stop using it until restart_drive() has run the sequence again.
    if (d.heartbeat.state() == NmtState::kBootUp && d.boot.phase() == BootPhase::kDone) {
      d.pdo_active = false;
      d.target_valid = false;
      d.cia402.invalidate_feedback(now, events_);
      cancel_homing(d, "the drive rebooted", now);
      if (retries()) {
        // kNodeRebooted said it; booted again at once, without waiting for a RESET.
        d.missing = true;
        retry_boot(d, now);
      } else {
        d.lost = true;
      }
    }
  } else if (fc == kCobEmcy) {
    d.emcy.on_frame(frame, now, events_);
  }
}

void Master::go_missing(Drive& d, std::int64_t now, can::FrameSink& out, std::uint32_t object) {
  cancel_homing(d, "the drive is missing", now);
  sdo_.cancel(d.node, now, &out);
  d.pdo_active = false;
  d.silent = false;
  d.target_valid = false;
  d.boot_reported = true;
  d.cia402.invalidate_feedback(now, events_);
  // Not watched while it is away: a heartbeat is news (on_frame), its absence is not.
  d.heartbeat.stop();
  if (!d.missing) {
    d.missing = true;
    d.retry_delay = config_.boot_retry_initial_ns;
    events_.push({EventKind::kNodeMissing, d.node,
                  static_cast<std::uint32_t>(d.retry_delay / 1'000'000), object, now});
  } else {
    d.retry_delay = std::min(2 * d.retry_delay, config_.boot_retry_max_ns);
  }
  d.retry_at = now + d.retry_delay;
}

void Master::retry_boot(Drive& d, std::int64_t now) {
  d.heartbeat.start(now);
  d.boot.start(now);
  d.boot_reported = false;
}

void Master::poll(std::int64_t now, can::FrameSink& out) {
  for (auto& dp : drives_) {
    Drive& d = *dp;
    if (d.missing && d.boot_reported && now >= d.retry_at) retry_boot(d, now);
    d.boot.poll(now, sdo_, out);
    if (!d.boot_reported) {
      if (d.boot.phase() == BootPhase::kDone) {
        d.boot_reported = true;
        d.missing = false;
        d.pdo_active = true;
        d.silent = false;
        d.syncs_since_tpdo = 0;
        d.heartbeat.node_started();
        events_.push({EventKind::kBootDone, d.node, 0, 0, now});
      } else if (d.boot.phase() == BootPhase::kFailed) {
        if (retries() && d.boot.failure_abort_code() == sdo_abort::kTimeout) {
          const BootStep& s = d.boot.steps()[d.boot.step_index()];
          go_missing(d, now, out, (std::uint32_t{s.index} << 8) | s.subindex);
        } else {
          d.boot_reported = true;
          events_.push({EventKind::kBootFailed, d.node, d.boot.failure_abort_code(),
                        static_cast<std::uint32_t>(d.boot.step_index()), now});
          if (d.missing) {
            // It answered, then refused: tried again on the back-off, never back to back.
            d.retry_delay = std::min(2 * d.retry_delay, config_.boot_retry_max_ns);
            d.retry_at = now + d.retry_delay;
          }
        }
      }
    }
    d.heartbeat.poll(now, events_);
    // Configured, then silent: missing until it is heard again (kHeartbeatLost said it first).
    if (retries() && !d.missing && d.boot.phase() == BootPhase::kDone && d.boot_reported &&
        d.heartbeat.status() == HeartbeatStatus::kLost) {
      go_missing(d, now, out, 0);
    }
  }
  sdo_.poll(now, out);
  heartbeat_.poll(now, out);
}

bool Master::booted() const {
  for (const auto& d : drives_) {
    if (d->boot.phase() != BootPhase::kDone || !d->boot_reported || d->missing) return false;
  }
  return !drives_.empty();
}

bool Master::configured(std::size_t i) const {
  const Drive& d = *drives_[i];
  return d.boot.phase() == BootPhase::kDone && d.boot_reported && !d.missing && !d.lost;
}

bool Master::boot_failed() const {
  for (const auto& d : drives_) {
    if (d->boot.phase() == BootPhase::kFailed && !d->missing) return true;
  }
  return false;
}

void Master::supervise(Drive& d, std::int64_t now) {
  if (!d.pdo_active) return;
  // syncs_since_tpdo counts SYNCs sent since the last TPDO1; the drive answers each SYNC, so by
  // the next cycle a healthy drive has brought it back to 0.
  if (!d.silent && d.syncs_since_tpdo >= static_cast<std::uint32_t>(config_.max_missed_tpdo)) {
    d.silent = true;
    d.target_valid = false;
    events_.push({EventKind::kTpdoSilence, d.node, d.syncs_since_tpdo, 0, now});
    d.cia402.invalidate_feedback(now, events_);
  }
}

CycleReport Master::cycle(std::int64_t now, std::span<const std::int32_t> targets,
                          can::FrameSink& out) {
  CycleReport report;
  // After a bus-off nothing is known about the drives: no SYNC, so they are not driven on.
  if (bus_off_) return report;
  if (!sync_.running()) sync_.start(now);
  if (!sync_.due(now)) return report;

  for (std::size_t i = 0; i < drives_.size(); ++i) {
    Drive& d = *drives_[i];
    d.heartbeat.poll(now, events_);
    supervise(d, now);
    const bool homing = step_homing(d, now);
    const std::uint16_t cw = d.homing.controlword(d.cia402.step(now, events_));
    // Without a fresh actual position there is no safe target to send, so no RPDO at all.
    if (!d.pdo_active || !d.cia402.has_feedback()) continue;
    // Homing: the drive moves by itself and its position may be redefined (0x607C), so the target
    // follows the actual position until the drive is back in CSP, and holds it in the cycle the
    // homing ends in: the caller's target for it is older than the kHomingDone it has not seen.
    if (!d.cia402.operation_enabled() || !d.target_valid || homing) {
      d.target = homing ? d.cia402.position_actual() : d.cia402.hold_target();
      d.target_valid = true;
    }
    if (d.cia402.operation_enabled() && i < targets.size() && !homing) {
      const std::int64_t step = std::int64_t{targets[i]} - d.target;
      if (d.max_step > 0 && std::llabs(step) > std::int64_t{d.max_step}) {
        events_.push(
            {EventKind::kTargetRejected, d.node,
             static_cast<std::uint32_t>(TargetRejection::kStepTooLarge),
             static_cast<std::uint32_t>(std::min<std::int64_t>(std::llabs(step), UINT32_MAX)),
             now});
      } else {
        d.target = targets[i];
      }
    }
    out.push(pack_rpdo1(d.node, cw, d.target));
    ++report.rpdos;
  }

  // SYNC after the RPDOs: the drives apply what they received before this SYNC at this SYNC.
  sync_.poll(now, out);
  report.sent = true;
  report.missed_periods = static_cast<std::uint32_t>(sync_.last_missed());
  if (report.missed_periods > 0) {
    events_.push({EventKind::kSyncMissed, 0, report.missed_periods, 0, now});
  }
  for (auto& d : drives_) {
    if (d->pdo_active) ++d->syncs_since_tpdo;
  }
  heartbeat_.poll(now, out);
  return report;
}

void Master::cancel_homing(Drive& d, const char* why, std::int64_t now) {
  d.homing.cancel(why, now);
  report_homing(d, now);
}

bool Master::step_homing(Drive& d, std::int64_t now) {
  const bool homing = d.homing.active() || d.homing.outside_csp();
  d.homing.poll(d.cia402, now);
  d.cia402.set_outside_csp(d.homing.outside_csp());
  report_homing(d, now);
  return homing || d.homing.outside_csp();
}

void Master::report_homing(Drive& d, std::int64_t now) {
  if (d.homing_reported || d.homing.active()) return;
  d.homing_reported = true;
  if (d.homing.phase() == HomingPhase::kDone) {
    events_.push({EventKind::kHomingDone, d.node,
                  static_cast<std::uint32_t>(d.homing.home_position()), 0, now});
  } else {
    events_.push({EventKind::kHomingFailed, d.node, d.homing.failure_code(), 0, now});
  }
}

void Master::stop_homing(std::size_t i, std::int64_t now) {
  Drive& d = *drives_[i];
  if (!d.homing.active()) return;
  d.homing.stop(now);
  report_homing(d, now);
}

void Master::home(std::size_t i, std::int64_t now) {
  Drive& d = *drives_[i];
  d.homing.start(d.homing_setup, d.cia402, now, sdo_);
  d.cia402.set_outside_csp(d.homing.outside_csp());
  d.homing_reported = false;
  report_homing(d, now);  // refused at once (not enabled)
}

void Master::enable(std::int64_t now) {
  for (auto& d : drives_) d->cia402.enable(now);
}
void Master::disable(std::int64_t now) {
  for (auto& d : drives_) d->cia402.disable(now);
}
void Master::quick_stop(std::int64_t now) {
  for (auto& d : drives_) d->cia402.quick_stop(now);
}
void Master::fault_reset(std::int64_t now) {
  for (auto& d : drives_) d->cia402.fault_reset(now);
}

bool Master::all_enabled() const {
  for (const auto& d : drives_) {
    if (!d->pdo_active || !d->cia402.operation_enabled()) return false;
  }
  return !drives_.empty();
}

DriveStatus Master::status(std::size_t i) const {
  const Drive& d = *drives_[i];
  DriveStatus s;
  s.node = d.node;
  s.boot = d.boot.phase();
  s.nmt = d.heartbeat.state();
  s.heartbeat = d.heartbeat.status();
  s.state = d.cia402.state();
  s.statusword = d.cia402.statusword();
  s.position_actual = d.cia402.position_actual();
  s.target = d.target;
  s.tpdo_age_cycles = d.syncs_since_tpdo;
  s.feedback_fresh = d.pdo_active && !d.silent && d.cia402.has_feedback();
  s.lost = d.lost;
  s.missing = d.missing;
  s.request = d.cia402.current_request();
  s.request_status = d.cia402.request_status();
  s.homing = d.homing.phase();
  return s;
}

}  // namespace gantry::canopen
