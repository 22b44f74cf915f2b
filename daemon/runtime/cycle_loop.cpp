#include "gantry/runtime/cycle_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

#include "gantry/protocol/reply.hpp"

namespace gantry::runtime {

namespace {
// `energized`: some drive is enabled, being enabled, homing or moving. A drive that goes silent or
// reboots then is a fault; with every drive off (and boot retries configured) it is only missing,
// and the master boots it again when it returns.
bool is_fault(const canopen::Event& e, bool energized) {
  using K = canopen::EventKind;
  switch (e.kind) {
    case K::kHeartbeatBootTimeout:
    case K::kHeartbeatLost:
    case K::kNodeRebooted:
    case K::kTpdoSilence:
      return energized;
    case K::kDriveFault:
    case K::kFollowingError:
    case K::kBootFailed:
    case K::kLeftOperationEnabled:
    case K::kBusOff:
    case K::kTargetRejected:  // the master's last line of defence caught a step: a fault
      return true;
    case K::kHomingFailed:
      // STOP ends a homing on purpose; a lost drive is a fault of its own.
      return e.code != canopen::Homing::kStopped && e.code != canopen::Homing::kCancelled;
    case K::kStateMachineFailed:
      // A drive that did not enable stops the group (FAULT enable_failed) rather than leaving it
      // Disabled with POWER on accepted and nothing said. Failed disables and quick stops are
      // the shutdown's and the fault reaction's business.
      return e.code == static_cast<std::uint32_t>(canopen::Cia402Request::kEnable);
    default:
      return false;
  }
}

// A fault reset still running on some drive: an enable posted with it must wait, or it would
// replace the reset edge on that drive (one request at a time) and fail on a drive in fault.
bool fault_reset_running(const canopen::Master& master) {
  for (std::size_t d = 0; d < master.drive_count(); ++d) {
    const canopen::Cia402Drive& drive = master.drive(d);
    if (drive.current_request() == canopen::Cia402Request::kFaultReset &&
        drive.request_status() == canopen::RequestStatus::kRunning) {
      return true;
    }
  }
  return false;
}
}  // namespace

CycleLoop::CycleLoop(const CycleConfig& config, can::Bus& bus, canopen::Master& master,
                     SetpointRing& ring, RtEventQueue& events, RtShared& shared)
    : config_(config),
      bus_(bus),
      master_(master),
      ring_(ring),
      events_(events),
      shared_(shared),
      sink_(bus) {}

std::size_t CycleLoop::drives() const {
  return std::min<std::size_t>(master_.drive_count(), kMaxDrives);
}

bool CycleLoop::target_axis(int axis, double mm) {
  bool ok = true;
  for (std::size_t d = 0; d < drives(); ++d) {
    if (config_.drive_axis[d] != axis) continue;
    const auto c = config_.scales[d].to_counts(mm);
    const std::int64_t t = c ? std::int64_t{*c} + hold_offset_[d] : 0;
    if (c && t >= std::numeric_limits<std::int32_t>::min() &&
        t <= std::numeric_limits<std::int32_t>::max()) {
      targets_[d] = static_cast<std::int32_t>(t);
    } else {
      ok = false;
    }
  }
  return ok;
}

void CycleLoop::take_hold_offset(std::size_t d) {
  const int a = config_.drive_axis[d];
  if (a < 0 || static_cast<std::size_t>(a) == d || static_cast<std::size_t>(a) >= drives()) return;
  const auto first = static_cast<std::size_t>(a);
  const double mm = config_.scales[first].to_mm(master_.status(first).position_actual);
  const auto level = config_.scales[d].to_counts(mm);
  const std::int64_t off =
      level ? std::int64_t{master_.status(d).position_actual} - std::int64_t{*level} : 0;
  hold_offset_[d] = static_cast<std::int32_t>(std::clamp<std::int64_t>(
      off, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()));
}

std::uint32_t CycleLoop::axes_of(std::uint32_t drive_bits) const {
  std::uint32_t all = 0, missing = 0;
  for (std::size_t d = 0; d < drives(); ++d) {
    const int a = config_.drive_axis[d];
    if (a < 0 || a >= 32) continue;
    all |= 1u << a;
    if (!(drive_bits & (1u << d))) missing |= 1u << a;
  }
  return all & ~missing;
}

void CycleLoop::publish_missing() {
  // By axis (STATUS and POWER's drives_missing name axes): an axis is missing when one of its
  // drives is.
  std::uint32_t missing = 0;
  for (std::size_t d = 0; d < drives(); ++d) {
    // Lost drives (bus-off, a reboot without retries) are booted by the RESET of their fault.
    const int a = config_.drive_axis[d];
    if (!master_.configured(d) && !master_.status(d).lost && a < 32) missing |= 1u << a;
  }
  shared_.drives_missing.store(missing, std::memory_order_release);
}

void CycleLoop::start(std::int64_t now) {
  now_ = now;
  master_.start(now);
  publish_missing();  // every drive, until booted
  master_.poll(now, sink_);
  bus_.flush();
}

void CycleLoop::run_once(std::int64_t now, const CycleTiming& timing) {
  now_ = now;
  woke_ = timing.woke_ns != 0 ? timing.woke_ns : now;
  // Taken before this cycle's frames: a drive that vanishes takes its own state with it.
  was_energized_ = energized();
  watch_timing(timing, now);
  receive(now);
  track_positions(now);
  watch_skew(now);
  serve_requests(now);
  serve_jog(now);
  master_.poll(now, sink_);
  // A setpoint is taken only in a cycle in which the master will send it: one popped in a cycle
  // without SYNC would be lost to the drives.
  const bool due = !master_.cycle_running() || now >= master_.next_cycle_deadline();
  // Once running, the cycle goes on while a drive is missing or booted again: the others keep
  // their SYNC (and a stop ramp its setpoints); it starts when every drive is booted.
  if ((master_.booted() || master_.cycle_running()) && due) {
    take_setpoint(now);
    const auto report = master_.cycle(
        now, std::span<const std::int32_t>(targets_.data(), master_.drive_count()), sink_);
    if (report.missed_periods > 0) {
      shared_.overruns.fetch_add(report.missed_periods, std::memory_order_relaxed);
    }
    if (report.sent) ++syncs_;
    if (trace_ || job_trace_) trace_cycle(report.sent);
  }
  watch_homing();
  bus_.flush();
  forward_master_events();
  watch_error_passive(now);
  publish();
  shared_.cycles.fetch_add(1, std::memory_order_release);
}

void CycleLoop::receive(std::int64_t now) {
  while (auto f = bus_.receive()) master_.on_frame(f->frame, now, sink_);
  while (auto e = bus_.poll_event()) {
    using K = can::BusEventKind;
    // Bus-off raises kBusOff in the master (a fault); error passive is timed here: it ends with
    // the controller's next lower state (warning, active) or its restart.
    if (e->kind == K::kBusOff) {
      master_.on_bus_off(now);
      passive_since_ = -1;
    } else if (e->kind == K::kErrorPassive) {
      if (passive_since_ < 0) passive_since_ = now;
    } else if (e->kind == K::kErrorWarning || e->kind == K::kErrorActive ||
               e->kind == K::kRestarted) {
      passive_since_ = -1;
      passive_reported_ = false;
    }
    events_.push({RtEventKind::kBusEvent, canopen::EventKind::kEmcy, 0,
                  static_cast<std::uint32_t>(e->kind), e->detail, now});
  }
}

void CycleLoop::watch_error_passive(std::int64_t now) {
  if (passive_since_ < 0 || passive_reported_ || config_.error_passive_limit_ns <= 0) return;
  if (now - passive_since_ < config_.error_passive_limit_ns) return;
  passive_reported_ = true;
  const auto ms = static_cast<std::uint32_t>((now - passive_since_) / 1'000'000);
  latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kBusErrorPassive), 0, ms,
              1);
  events_.push({RtEventKind::kBusErrorPassive, canopen::EventKind::kEmcy, 0, ms, 0, now});
}

void CycleLoop::watch_timing(const CycleTiming& t, std::int64_t now) {
  overrun_run_ = t.missed > 0 ? overrun_run_ + 1 : 0;
  const auto fault = static_cast<std::uint32_t>(LoopFault::kCycleOverrun);
  if (config_.overrun_fault_cycles > 0 && overrun_run_ == config_.overrun_fault_cycles) {
    latch_fault(FaultSource::kLoop, fault, 0, overrun_run_, 0);
    events_.push({RtEventKind::kOverrun, canopen::EventKind::kEmcy, 0, overrun_run_, 0, now});
  }
  if (config_.max_late_ns > 0 && t.late_ns > config_.max_late_ns) {
    const auto us =
        static_cast<std::uint32_t>(std::min<std::int64_t>(t.late_ns / 1000, UINT32_MAX));
    latch_fault(FaultSource::kLoop, fault, 0, us, 1);
    events_.push({RtEventKind::kOverrun, canopen::EventKind::kEmcy, 0, us, 1, now});
  }
}

void CycleLoop::latch_fault(FaultSource source, std::uint32_t kind, std::uint8_t node,
                            std::uint32_t code, std::uint32_t detail) {
  if (shared_.fault.load(std::memory_order_relaxed)) return;
  shared_.fault_source.store(static_cast<std::uint32_t>(source), std::memory_order_relaxed);
  shared_.fault_node.store(node, std::memory_order_relaxed);
  shared_.fault_kind.store(kind, std::memory_order_relaxed);
  shared_.fault_code.store(code, std::memory_order_relaxed);
  shared_.fault_detail.store(detail, std::memory_order_relaxed);
  shared_.fault.store(true, std::memory_order_release);
}

std::uint32_t CycleLoop::emcy_code_of(std::uint8_t node) const {
  for (std::size_t d = 0; d < master_.drive_count(); ++d) {
    const canopen::EmcyConsumer& emcy = master_.emcy(d);
    if (master_.status(d).node == node && emcy.active()) return emcy.last()->error_code;
  }
  return 0;
}

void CycleLoop::serve_requests(std::int64_t now) {
  // Fault reset first: it may start a new boot of lost drives, and an enable posted with it must
  // wait for that boot to finish.
  Request* requests[] = {&shared_.fault_reset, &shared_.clear_fault, &shared_.enable,
                         &shared_.disable,     &shared_.quick_stop,  &shared_.home,
                         &shared_.stop_homing};
  for (int i = 0; i < 7; ++i) {
    const std::uint32_t posted = requests[i]->posted.load(std::memory_order_acquire);
    if (posted == served_[i]) continue;
    // Served once booted, and once the fault resets posted with it are over.
    if (requests[i] == &shared_.enable && (!master_.booted() || fault_reset_running(master_))) {
      continue;
    }
    served_[i] = posted;
    if (requests[i] == &shared_.enable) {
      // A drive whose position is implausible is not enabled: that position would become its
      // target and the frame every later job is planned in.
      bool ok = true;
      for (std::size_t d = 0; d < drives(); ++d) {
        const canopen::DriveStatus st = master_.status(d);
        if (st.feedback_fresh && !plausible(d, st.position_actual, now)) ok = false;
      }
      if (!ok) continue;
    }
    if (requests[i] == &shared_.fault_reset) {
      // The RESET after an implausible position is the operator's word that the drives stand
      // where they say: their positions are taken as they come from now on.
      if (shared_.fault_source.load(std::memory_order_relaxed) ==
              static_cast<std::uint32_t>(FaultSource::kLoop) &&
          shared_.fault_kind.load(std::memory_order_relaxed) ==
              static_cast<std::uint32_t>(LoopFault::kImplausiblePosition)) {
        known_valid_.fill(false);
        known_lost_.fill(false);
      }
      // Drives that rebooted or fell silent need a new boot before a fault reset means anything.
      // Only drives that are in fault get the reset edge: to a drive that is holding in operation
      // enabled, the reset controlword would be a disable.
      for (std::size_t d = 0; d < master_.drive_count(); ++d) {
        const canopen::DriveStatus st = master_.status(d);
        if (st.lost) {
          master_.restart_drive(d, now, sink_, true);
        } else if (st.state == canopen::Cia402State::kFault ||
                   st.state == canopen::Cia402State::kFaultReactionActive) {
          master_.drive(d).fault_reset(now);
        }
      }
    } else if (requests[i] == &shared_.clear_fault) {
      // A skew that outlasts its RESET is a fault again at once, not only after it came back.
      skewed_.fill(false);
      shared_.fault_node.store(0, std::memory_order_relaxed);
      shared_.fault_kind.store(0, std::memory_order_relaxed);
      shared_.fault_code.store(0, std::memory_order_relaxed);
      shared_.fault_detail.store(0, std::memory_order_relaxed);
      shared_.fault_source.store(0, std::memory_order_relaxed);
      shared_.fault.store(false, std::memory_order_release);
      shared_.faults_cleared.fetch_add(1, std::memory_order_release);
    } else if (requests[i] == &shared_.enable) {
      master_.enable(now);
    } else if (requests[i] == &shared_.disable) {
      master_.disable(now);
    } else if (requests[i] == &shared_.home) {
      // An axis mask: both drives of a dual-drive axis home, each to its own switch.
      const std::uint32_t mask = shared_.home_mask.load(std::memory_order_acquire);
      for (std::size_t d = 0; d < drives(); ++d) {
        const int a = config_.drive_axis[d];
        if (a >= 32 || !(mask & (1u << a))) continue;
        homed_ &= ~(1u << d);  // homed anew, or not at all
        homing_ |= 1u << d;
        master_.home(d, now);
      }
      watch_homing();  // a drive refused at once (not enabled)
    } else if (requests[i] == &shared_.stop_homing) {
      for (std::size_t d = 0; d < drives(); ++d) {
        if (homing_ & (1u << d)) master_.stop_homing(d, now);
      }
      watch_homing();
    } else {
      // The drives stop by themselves: the stream is over (what is still queued is dropped).
      master_.quick_stop(now);
      abandon_motion();
    }
  }
}

void CycleLoop::track_positions(std::int64_t now) {
  for (std::size_t d = 0; d < drives(); ++d) {
    const canopen::DriveStatus st = master_.status(d);
    const bool on = st.state == canopen::Cia402State::kOperationEnabled;
    const bool gone = st.lost || st.missing;
    if (gone) homed_ &= ~(1u << d);  // rebooted, bus-off, away: its reference may be gone
    if (gone) {
      known_lost_[d] = true;
    } else if (on && !drive_on_[d]) {
      plausible(d, st.position_actual, now);  // enabled just now: checked once more
    } else if (st.feedback_fresh && !known_lost_[d]) {
      known_[d] = st.position_actual;
      known_at_[d] = now;
      known_valid_[d] = true;
    }
    drive_on_[d] = on;
  }
}

bool CycleLoop::plausible(std::size_t d, std::int32_t actual, std::int64_t now) {
  if (!known_valid_[d]) return true;
  const canopen::AxisScale& scale = config_.scales[d];
  const double dist_mm = std::fabs(scale.to_mm(actual) - scale.to_mm(known_[d]));
  double bound = config_.position_tolerance_mm;
  const auto axis = static_cast<std::size_t>(config_.drive_axis[d]);
  if (!known_lost_[d] && axis < config_.limits.axes.size()) {
    const AxisLimits& l = config_.limits.axes[axis];
    bound += 1.5 * std::max(-l.v_min, l.v_max) * static_cast<double>(now - known_at_[d]) * 1e-9;
  }
  if (dist_mm <= bound) {
    known_[d] = actual;
    known_at_[d] = now;
    known_lost_[d] = false;
    return true;
  }
  const auto um = static_cast<std::uint32_t>(std::min(dist_mm * 1000.0, 4.0e9));
  latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kImplausiblePosition),
              master_.status(d).node, um, um);
  events_.push({RtEventKind::kImplausiblePosition, canopen::EventKind::kEmcy,
                master_.status(d).node, um, static_cast<std::uint32_t>(d), now});
  return false;
}

void CycleLoop::watch_skew(std::int64_t now) {
  for (int a = 0; a < config_.axes && a < kMaxAxes; ++a) {
    const int second = config_.second_drive[a];
    if (second < 0 || static_cast<std::size_t>(second) >= drives()) continue;
    const auto first = static_cast<std::size_t>(a);
    const auto other = static_cast<std::size_t>(second);
    const canopen::DriveStatus s1 = master_.status(first);
    const canopen::DriveStatus s2 = master_.status(other);
    // Only two positions that mean the same: fresh, in CSP under the stream (not homing, each to
    // its own switch), both drives powered. Disabled, the beam is not held; at the enable the
    // check runs again before any setpoint moves it.
    const bool on = s1.state == canopen::Cia402State::kOperationEnabled &&
                    s2.state == canopen::Cia402State::kOperationEnabled;
    if (!on || !s1.feedback_fresh || !s2.feedback_fresh || s1.lost || s2.lost ||
        master_.homing_busy(first) || master_.homing_busy(other) ||
        s1.tpdo_age_cycles != s2.tpdo_age_cycles) {
      // Two positions sampled at different SYNCs differ by the motion in between (0.2 mm per
      // cycle at speed), not by a skew: a late TPDO is TPDO silence's to judge.
      continue;
    }
    const double skew_mm = std::fabs(config_.scales[first].to_mm(s1.position_actual) -
                                     config_.scales[other].to_mm(s2.position_actual));
    if (skew_mm <= config_.skew_window_mm[a]) {
      skewed_[a] = false;
      continue;
    }
    if (skewed_[a]) continue;
    skewed_[a] = true;
    const auto um = static_cast<std::uint32_t>(std::min(skew_mm * 1000.0, 4.0e9));
    // detail: both nodes and the skew in um (saturated at 65535), as the FAULT frame carries it.
    const std::uint32_t detail = std::uint32_t{s1.node} << 24 | std::uint32_t{s2.node} << 16 |
                                 std::min<std::uint32_t>(um, 0xFFFF);
    latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kSkew), s1.node, um,
                detail);
    events_.push({RtEventKind::kSkew, canopen::EventKind::kEmcy, s1.node, um, detail, now});
  }
}

void CycleLoop::take_setpoint(std::int64_t now) {
  // A drive that is not in operation enabled is sent its own actual position by the master; the
  // loop's target for it follows that, so the cycle in which the drive becomes enabled commands
  // where it is, never a target left over from before a fault or reboot.
  for (std::size_t d = 0; d < drives(); ++d) {
    const canopen::DriveStatus st = master_.status(d);
    if (st.state != canopen::Cia402State::kOperationEnabled) targets_[d] = st.position_actual;
    if (master_.homing_busy(d) && st.feedback_fresh) {
      // The drive moves by itself and may redefine its position: the commanded state follows
      // its actual position, so that CSP resumes exactly where it stands (no jump) and the next
      // job is planned from there. The axis's state is its first drive's.
      targets_[d] = st.position_actual;
      if (config_.drive_axis[d] == static_cast<int>(d) && d < static_cast<std::size_t>(kMaxAxes)) {
        last_.position[d] = config_.scales[d].to_mm(st.position_actual);
        last_.velocity[d] = last_.acceleration[d] = last_.jerk[d] = 0.0;
      }
    }
  }
  // While either drive of a dual-drive axis homes, both move by themselves: the second one's
  // offset follows, so each stands where its homing left it when CSP resumes.
  for (std::size_t d = 0; d < drives(); ++d) {
    const int a = config_.drive_axis[d];
    if (a < 0 || static_cast<std::size_t>(a) == d || static_cast<std::size_t>(a) >= drives())
      continue;
    if (master_.homing_busy(d) || master_.homing_busy(static_cast<std::size_t>(a))) {
      take_hold_offset(d);
    }
  }
  const bool enabled = master_.all_enabled();
  if (enabled && !was_enabled_) {
    // Operation enabled just now: the drives hold their actual positions, and so do we, from here.
    // The axis stands where its first drive does; a second drive keeps the skew it has (within
    // the window, or FAULT skew) as its hold offset, so the first setpoint moves it by no step.
    for (std::size_t d = 0; d < drives(); ++d) {
      targets_[d] = master_.status(d).position_actual;
      take_hold_offset(d);
      if (config_.drive_axis[d] != static_cast<int>(d) || d >= static_cast<std::size_t>(kMaxAxes))
        continue;
      last_.position[d] = config_.scales[d].to_mm(targets_[d]);
      last_.velocity[d] = last_.acceleration[d] = last_.jerk[d] = 0.0;
    }
    have_setpoint_ = true;
    events_.push({RtEventKind::kDrivesEnabled, canopen::EventKind::kEmcy, 0, 0, 0, now});
  } else if (!enabled && was_enabled_) {
    events_.push({RtEventKind::kDrivesDisabled, canopen::EventKind::kEmcy, 0, 0, 0, now});
  }
  was_enabled_ = enabled;

  from_ring_ = false;
  if (jogging_) {
    // Nothing is streamed while a jog runs (the state machine refuses jobs): the loop moves the
    // axis itself.
    follow_jog(now);
    shared_.moving.store(moving_, std::memory_order_release);
    shared_.enabled.store(enabled, std::memory_order_release);
    return;
  }
  // The jog's last setpoint (at rest) was the cycle before: the cycles held after it are no jog's.
  last_.flags &= static_cast<std::uint8_t>(~(kJogSetpoint | kJogStopping | kJogByDistance));
  Setpoint s;
  bool popped = ring_.pop(s);
  // After an underrun the job is over: the rest of it and the stop ramp the planner queues for it
  // arrive late and are dropped; only a new job's first setpoint, once the axes are at rest,
  // ends that.
  while (popped && discarding_ && (ramping_ || !(s.flags & kFirstOfJob) || (s.flags & kStopRamp))) {
    discard(s, now);
    popped = ring_.pop(s);
  }
  if (popped) {
    discarding_ = false;
    use_setpoint(s, now);
  } else if (ramping_) {
    follow_underrun_ramp(now);
  } else if (moving_) {
    start_underrun_ramp(now);
  }
  shared_.moving.store(moving_, std::memory_order_release);
  shared_.enabled.store(enabled, std::memory_order_release);
}

void CycleLoop::use_setpoint(const Setpoint& s, std::int64_t now) {
  from_ring_ = true;
  underrun_run_ = 0;
  for (int a = 0; a < config_.axes; ++a) {
    if (!target_axis(a, s.position[a])) {
      // Cannot be represented on the drive: hold the previous target rather than wrap around.
      events_.push({RtEventKind::kTargetOutOfRange, canopen::EventKind::kEmcy, 0,
                    static_cast<std::uint32_t>(a), 0, now});
    }
  }
  if ((s.flags & kFirstOfJob) && !(s.flags & kStopRamp)) {
    shared_.job_start_ns.store(now, std::memory_order_relaxed);
    shared_.started_job.store(s.job_id, std::memory_order_relaxed);
    shared_.jobs_started.fetch_add(1, std::memory_order_release);
  }
  if (s.flags & kFirstOfJob) {
    events_.push({RtEventKind::kJobStarted, canopen::EventKind::kEmcy, 0, s.job_id, s.flags, now});
  }
  moving_ = !(s.flags & kLastOfJob);
  if (s.flags & kLastOfJob) {
    finish_job(s);
    events_.push({RtEventKind::kJobFinished, canopen::EventKind::kEmcy, 0, s.job_id, s.flags, now});
  }
  last_ = s;
  have_setpoint_ = true;
}

void CycleLoop::finish_job(const Setpoint& s) {
  shared_.finished_job.store(s.job_id, std::memory_order_relaxed);
  shared_.finished_index.store(s.index, std::memory_order_relaxed);
  shared_.finished_flags.store(s.flags, std::memory_order_relaxed);
  shared_.finished_count.fetch_add(1, std::memory_order_release);
}

void CycleLoop::discard(const Setpoint& s, std::int64_t now) {
  ++discarded_;
  shared_.discarded.fetch_add(1, std::memory_order_relaxed);
  // Setpoints of the job while its ramp still runs: the ring refilled, but the axes have left the
  // plan, so the job cannot go on without a jump; it is over with the underrun's fault at once.
  if (ramping_) {
    latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kSetpointUnderrun), 0,
                static_cast<std::uint32_t>(underrun_run_), 0);
  }
  // The end of what the planner streamed for it still counts as an end, so that the stop the
  // fault asked for is seen to be over (once the axes are at rest, moving_ false).
  if (s.flags & kLastOfJob) {
    finish_job(s);
    events_.push({RtEventKind::kDiscarded, canopen::EventKind::kEmcy, 0,
                  static_cast<std::uint32_t>(discarded_), s.job_id, now});
  }
}

void CycleLoop::start_underrun_ramp(std::int64_t now) {
  // The planner fell behind: the job cannot go on from where the ring stopped, so the axes stop
  // from the last setpoint's state on a controlled, jerk-limited ramp within the machine limits
  // (never a hold from speed: that is an infinite jerk).
  std::array<AxisMotion, kMaxAxes> from{};
  for (int a = 0; a < config_.axes; ++a) {
    from[a] = {last_.position[a], last_.velocity[a], last_.acceleration[a]};
  }
  underrun_stop_ = plan_controlled_stop(
      std::span<const AxisMotion>(from.data(), static_cast<std::size_t>(config_.axes)),
      config_.limits);
  discarding_ = true;
  if (!underrun_stop_.within_limits) {
    // No ramp within the limits from here: the drives' own quick stop (0x6040 = 0x02).
    master_.quick_stop(now);
    moving_ = false;
    ++underrun_run_;
    shared_.underruns.fetch_add(1, std::memory_order_relaxed);
    latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kSetpointUnderrun), 0, 1,
                1);
    events_.push({RtEventKind::kUnderrun, canopen::EventKind::kEmcy, 0, 0, 1, now});
    return;
  }
  ramping_ = true;
  ramp_cycles_ = 0;
  events_.push({RtEventKind::kUnderrun, canopen::EventKind::kEmcy, 0,
                static_cast<std::uint32_t>(underrun_stop_.duration_s * 1000.0 + 0.5), 0, now});
  follow_underrun_ramp(now);
}

void CycleLoop::follow_underrun_ramp(std::int64_t now) {
  (void)now;
  ++ramp_cycles_;
  ++underrun_run_;
  shared_.underruns.fetch_add(1, std::memory_order_relaxed);
  if (underrun_run_ == config_.underrun_fault_cycles) {
    latch_fault(FaultSource::kLoop, static_cast<std::uint32_t>(LoopFault::kSetpointUnderrun), 0,
                static_cast<std::uint32_t>(underrun_run_), 0);
  }
  const double t = ramp_cycles_ * config_.period_s;
  const bool done = t >= underrun_stop_.duration_s;
  for (int a = 0; a < config_.axes; ++a) {
    const AxisState st = underrun_stop_.state(a, t);
    last_.position[a] = st.p;
    last_.velocity[a] = done ? 0.0 : st.v;
    last_.acceleration[a] = done ? 0.0 : st.a;
    last_.jerk[a] = done ? 0.0 : st.j;
    target_axis(a, st.p);
  }
  last_.flags = kUnderrunRamp;
  last_.t += config_.period_s;
  if (done) {
    ramping_ = false;
    moving_ = false;
  }
}

void CycleLoop::abandon_motion() {
  if (jogging_) end_jog(static_cast<std::uint32_t>(daemon::protocol::JogEnd::kFault));
  if (!moving_ && !ramping_) return;
  moving_ = ramping_ = false;
  discarding_ = true;
  for (int a = 0; a < kMaxAxes; ++a) {
    last_.velocity[a] = last_.acceleration[a] = last_.jerk[a] = 0.0;
  }
}

void CycleLoop::serve_jog(std::int64_t now) {
  using daemon::protocol::JogEnd;
  const std::uint32_t posted = shared_.jog.posted.load(std::memory_order_acquire);
  if (posted != jog_served_) {
    jog_served_ = posted;
    const std::uint32_t session = shared_.jog_session.load(std::memory_order_relaxed);
    const auto axis = static_cast<int>(shared_.jog_axis.load(std::memory_order_relaxed));
    const double v = shared_.jog_velocity.load(std::memory_order_relaxed);
    if (jogging_ && session == jog_session_) {
      jog_.command(v);
      jog_refreshed_ = now;
    } else if (!jogging_ && session != jog_session_) {
      jog_session_ = session;
      const double distance = shared_.jog_distance.load(std::memory_order_relaxed);
      if (moving_ || ramping_ || !have_setpoint_ || axis < 0 || axis >= config_.axes ||
          !master_.all_enabled()) {
        // Cannot start from rest here (the state machine allows a jog only in Standstill, with
        // the drives enabled): over at once, and said so.
        jog_end_why_ = static_cast<std::uint32_t>(JogEnd::kFault);
        jog_end_pending_ = true;
      } else if (jog_ = motion::JogGenerator(config_.jog_limits[axis], config_.period_s,
                                             last_.position[axis]);
                 distance != 0.0 && !jog_.move_by(distance, v)) {
        // The state machine refuses a target beyond the soft limits already; the loop keeps
        // them by its own commanded position too: over at once, nothing moved.
        jog_end_why_ = static_cast<std::uint32_t>(JogEnd::kSoftLimit);
        jog_end_pending_ = true;
      } else {
        // From the commanded state, at rest: the jog starts where the last job or jog ended.
        if (distance == 0.0) jog_.command(v);
        jog_axis_ = axis;
        jogging_ = true;
        jog_by_distance_ = distance != 0.0;
        jog_refreshed_ = now;
        jog_why_ = 0;
        jog_cycles_ = 0;
        for (int a = 0; a < kMaxAxes; ++a) {
          last_.velocity[a] = last_.acceleration[a] = last_.jerk[a] = 0.0;
        }
        last_.job_id = 0;
        last_.index = 0;
      }
    }
  }
  const std::uint32_t stops = shared_.jog_stop.posted.load(std::memory_order_acquire);
  if (stops != jog_stop_served_) {
    jog_stop_served_ = stops;
    if (jogging_ && !jog_.stopped()) {
      jog_.stop();
      jog_why_ = static_cast<std::uint32_t>(JogEnd::kStop);
    }
  }
}

void CycleLoop::follow_jog(std::int64_t now) {
  using daemon::protocol::JogEnd;
  // The dead-man guards motion: a jog told 0 is on its ramp to rest already.
  if (jog_.moving() && now - jog_refreshed_ > config_.jog_deadman_ns) {
    jog_.stop();
    jog_why_ = static_cast<std::uint32_t>(JogEnd::kDeadman);
  }
  const AxisState st = jog_.next();
  const int a = jog_axis_;
  last_.position[a] = st.p;
  last_.velocity[a] = st.v;
  last_.acceleration[a] = st.a;
  last_.jerk[a] = st.j;
  target_axis(a, st.p);
  last_.flags = kJogSetpoint | (jog_.stopped() ? kJogStopping : 0) |
                (jog_by_distance_ ? kJogByDistance | (jog_.at_rest() ? kLastOfJob : 0) : 0);
  last_.index = ++jog_cycles_;
  last_.t += config_.period_s;
  moving_ = true;
  if (jog_.at_rest()) {
    end_jog(jog_.limited()   ? static_cast<std::uint32_t>(JogEnd::kSoftLimit)
            : jog_.reached() ? static_cast<std::uint32_t>(JogEnd::kDistanceReached)
            : jog_why_ != 0  ? jog_why_
                             : static_cast<std::uint32_t>(JogEnd::kAtRest));
  }
}

void CycleLoop::end_jog(std::uint32_t why) {
  jogging_ = false;
  moving_ = false;
  for (int a = 0; a < kMaxAxes; ++a) {
    last_.velocity[a] = last_.acceleration[a] = last_.jerk[a] = 0.0;
  }
  jog_end_why_ = why;
  jog_end_pending_ = true;  // published with the commanded state it ended at (publish())
}

void CycleLoop::trace_cycle(bool sent) {
  SentSetpoint e;
  e.setpoint = last_;
  if (!moving_) {
    for (int a = 0; a < kMaxAxes; ++a) {
      e.setpoint.velocity[a] = e.setpoint.acceleration[a] = e.setpoint.jerk[a] = 0.0;
    }
  }
  e.targets = targets_;
  e.enabled = was_enabled_;
  e.from_ring = from_ring_;
  e.sent = sent;
  for (std::size_t d = 0; d < drives(); ++d) {
    const canopen::DriveStatus st = master_.status(d);
    const bool stopping = (st.request == canopen::Cia402Request::kQuickStop ||
                           st.request == canopen::Cia402Request::kDisable) &&
                          st.request_status == canopen::RequestStatus::kRunning;
    // A drive enabled before the others is held where it stands until all are (the stream's
    // position for it is then not what it is sent); while a stream moves, it follows it.
    // A homing drive moves by itself and is sent its own position.
    e.followed[d] = sent && !st.lost && st.state == canopen::Cia402State::kOperationEnabled &&
                    !stopping && !master_.homing_busy(d) && (was_enabled_ || moving_);
    e.actual[d] = st.position_actual;
    e.actual_age[d] = st.tpdo_age_cycles;
    e.actual_valid[d] = st.feedback_fresh && !st.lost;
  }
  e.sync = syncs_;
  e.moving = moving_ || ramping_;
  e.woke_ns = woke_;
  if (trace_) trace_->push(e);
  if (job_trace_) job_trace_->push(e);
}

void CycleLoop::watch_homing() {
  const bool was = homing_ != 0;
  for (std::size_t d = 0; d < drives(); ++d) {
    const std::uint32_t bit = 1u << d;
    if (!(homing_ & bit) || master_.homing(d).active()) continue;
    homing_ &= ~bit;
    if (master_.homing(d).phase() == canopen::HomingPhase::kDone) homed_ |= bit;
  }
  // By axis: a dual-drive axis is homed when both its drives are, homing while either is.
  shared_.homed.store(axes_of(homed_), std::memory_order_relaxed);
  std::uint32_t homing_axes = 0;
  for (std::size_t d = 0; d < drives(); ++d) {
    if ((homing_ & (1u << d)) && config_.drive_axis[d] < 32)
      homing_axes |= 1u << config_.drive_axis[d];
  }
  shared_.homing.store(homing_axes, std::memory_order_relaxed);
  if (was && homing_ == 0) shared_.homings_ended.fetch_add(1, std::memory_order_release);
}

bool CycleLoop::energized() const {
  if (master_.config().boot_retry_initial_ns <= 0) return true;  // no retries: every loss faults
  if (moving_ || ramping_ || homing_ != 0) return true;
  for (std::size_t d = 0; d < master_.drive_count(); ++d) {
    const canopen::Cia402Drive& drive = master_.drive(d);
    const canopen::Cia402State s = drive.state();
    if (s == canopen::Cia402State::kOperationEnabled || s == canopen::Cia402State::kSwitchedOn ||
        s == canopen::Cia402State::kQuickStopActive ||
        (drive.current_request() == canopen::Cia402Request::kEnable &&
         drive.request_status() == canopen::RequestStatus::kRunning)) {
      return true;
    }
  }
  return false;
}

void CycleLoop::forward_master_events() {
  using K = canopen::EventKind;
  while (auto e = master_.pop_event()) {
    if (is_fault(*e, was_energized_ || energized())) {
      // A drive's own fault is named by its EMCY code. An EMCY that comes after the statusword
      // still fills it in, as long as the housekeeping thread has not sent the FAULT yet.
      const bool drive_reported = e->kind == K::kDriveFault || e->kind == K::kFollowingError;
      latch_fault(FaultSource::kCanopen, static_cast<std::uint32_t>(e->kind), e->node, e->code,
                  drive_reported ? emcy_code_of(e->node) : e->code);
    } else if (e->kind == K::kEmcy && shared_.fault.load(std::memory_order_relaxed) &&
               shared_.fault_node.load(std::memory_order_relaxed) == e->node &&
               shared_.fault_detail.load(std::memory_order_relaxed) == 0) {
      const auto k = static_cast<K>(shared_.fault_kind.load(std::memory_order_relaxed));
      const bool from_master = shared_.fault_source.load(std::memory_order_relaxed) ==
                               static_cast<std::uint32_t>(FaultSource::kCanopen);
      if (from_master && (k == K::kDriveFault || k == K::kFollowingError)) {
        shared_.fault_detail.store(e->code, std::memory_order_relaxed);
      }
    }
    events_.push({RtEventKind::kCanopen, e->kind, e->node, e->code, e->detail, e->time_ns});
  }
}

void CycleLoop::publish() {
  shared_.booted.store(master_.booted(), std::memory_order_release);
  shared_.boot_failed.store(master_.boot_failed(), std::memory_order_release);
  publish_missing();
  // The bus counts every frame it lost, those its send() refused included (which the sink
  // counts as well): taking the bus's count alone counts each lost frame once.
  const can::BusCounters bc = bus_.counters();
  shared_.tx_dropped.store(bc.dropped, std::memory_order_relaxed);
  shared_.tx_queued.store(bc.queued, std::memory_order_relaxed);
  shared_.tx_enobufs.store(bc.enobufs, std::memory_order_relaxed);
  shared_.rx_overflow.store(bc.rx_overflow, std::memory_order_relaxed);
  shared_.master_events_dropped.store(master_.events_dropped(), std::memory_order_relaxed);
  if (have_setpoint_) {
    CommandedState::Snapshot snap;
    for (int a = 0; a < kMaxAxes; ++a) {
      snap.position[a] = last_.position[a];
      snap.velocity[a] = moving_ ? last_.velocity[a] : 0.0;
      snap.acceleration[a] = moving_ ? last_.acceleration[a] : 0.0;
    }
    snap.job_id = last_.job_id;
    snap.index = last_.index;
    snap.t = last_.t;
    shared_.commanded.publish(snap);
  }
  if (jog_end_pending_) {
    // After the state it ended at and `moving` false: the next job is planned from there.
    jog_end_pending_ = false;
    shared_.moving.store(moving_, std::memory_order_release);
    shared_.jog_end.store(jog_end_why_, std::memory_order_relaxed);
    shared_.jog_ended_session.store(jog_session_, std::memory_order_release);
  }
}

}  // namespace gantry::runtime
