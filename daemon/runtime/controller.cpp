#include "gantry/runtime/controller.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <iterator>

#include "gantry/can/bus_event_text.hpp"
#include "gantry/can/frame_text.hpp"
#include "gantry/canopen/homing.hpp"
#include "gantry/protocol/job_caps.hpp"
#include "gantry/protocol/protocol_error.hpp"
#include "gantry/protocol/reply_text.hpp"

namespace gantry::runtime {

namespace proto = daemon::protocol;

namespace {

proto::ProtocolError plan_error(ErrorCode core) {
  switch (core) {
    case ErrorCode::kInfeasible:
      return proto::ProtocolError::kPlanInfeasible;
    case ErrorCode::kOutsideWorkspace:
      return proto::ProtocolError::kOutsideWorkspace;
    default:
      return proto::ProtocolError::kPlanFailed;
  }
}

// Which faults of the CANopen master stop the machine, and how the protocol names them.
std::optional<proto::FaultCode> fault_code(canopen::EventKind k) {
  using K = canopen::EventKind;
  switch (k) {
    case K::kFollowingError:
      return proto::FaultCode::kFollowingError;
    case K::kTpdoSilence:
      return proto::FaultCode::kTpdoSilence;
    case K::kHeartbeatLost:
    case K::kHeartbeatBootTimeout:
    case K::kNodeRebooted:
      return proto::FaultCode::kHeartbeatLost;
    case K::kDriveFault:
      return proto::FaultCode::kDriveFault;
    case K::kStateMachineFailed:
    case K::kBootFailed:
    case K::kLeftOperationEnabled:  // a drive that is not in operation enabled (any more)
      return proto::FaultCode::kEnableFailed;
    case K::kBusOff:
      return proto::FaultCode::kBusOff;
    case K::kTargetRejected:
      return proto::FaultCode::kImplausiblePosition;
    case K::kHomingFailed:
      return proto::FaultCode::kHomingFailed;
    default:
      return std::nullopt;
  }
}

// The protocol's fault code and a name for the log, for the fault the RT loop latched.
struct FaultName {
  proto::FaultCode code = proto::FaultCode::kDriveFault;
  const char* text = "";
};
FaultName fault_name(FaultSource source, std::uint32_t kind) {
  if (source == FaultSource::kLoop) {
    switch (static_cast<LoopFault>(kind)) {
      case LoopFault::kBusErrorPassive:
        return {proto::FaultCode::kBusOff, "CAN controller error passive too long"};
      case LoopFault::kSetpointUnderrun:
        return {proto::FaultCode::kSetpointUnderrun, "setpoint ring ran dry during a move"};
      case LoopFault::kCycleOverrun:
        return {proto::FaultCode::kCycleOverrun, "RT loop late"};
      case LoopFault::kImplausiblePosition:
        return {proto::FaultCode::kImplausiblePosition, "implausible position at enable"};
      case LoopFault::kSkew:
        return {proto::FaultCode::kSkew, "skew of a dual-drive axis beyond its window"};
    }
    return {proto::FaultCode::kDriveFault, "unknown RT loop fault"};
  }
  const auto k = static_cast<canopen::EventKind>(kind);
  return {fault_code(k).value_or(proto::FaultCode::kDriveFault), canopen::to_string(k)};
}

// Why a drive's homing failed (canopen::Homing::failure_code, the FAULT's detail).
const char* homing_failure_text(std::uint32_t code) {
  using H = canopen::Homing;
  switch (code) {
    case H::kSdoFailed:
      return "an SDO transfer of the homing objects or 0x6060/0x6061 failed";
    case H::kHomingErrorBit:
      return "the drive reported a homing error (statusword bit 13), e.g. no switch found";
    case H::kTimedOut:
      return "not attained within homing_timeout_s";
    case H::kLeftOperationEnabled:
      return "the drive was not, or no longer, in operation enabled";
    case H::kModeNotConfirmed:
      return "the drive did not confirm the mode in 0x6061";
    case H::kCancelled:
      return "the drive was lost";
    case H::kStopped:
      return "stopped";
    default:
      return "unknown";
  }
}

// The planner's prediction for a job timed against vibration modes, for the log: every mode on
// its axis, and what the suppression cost against the time-optimal plan.
std::string residual_line(const StreamerEvent& e, double tolerance_mm) {
  std::string line;
  for (const ModeResidual& r : e.residuals) {
    line += fmt::format("{}{} {:g} Hz (damping {:g}) {:.2f} um", line.empty() ? "" : ", ",
                        axis_name(r.axis), r.frequency_hz, r.damping, r.residual * 1e3);
  }
  line += fmt::format(" (tolerance {:g} um); ", tolerance_mm * 1e3);
  line += e.time_optimal_s > 0.0 ? fmt::format("{:.4f}x the time-optimal plan's {:.4f} s",
                                               e.total_time / e.time_optimal_s, e.time_optimal_s)
                                 : std::string("the time-optimal plan already met it");
  return line;
}

// The windowed search's budget for the planning log line: nothing where it had none.
std::string budget_text(int windowed_budget) {
  return windowed_budget > 0 ? fmt::format(", windowed budget {}", windowed_budget) : std::string();
}

}  // namespace

Controller::Controller(const ControllerConfig& config, can::Bus* job_bus, RtShared& shared,
                       Streamer& streamer, RtEventQueue& events,
                       std::shared_ptr<spdlog::logger> log)
    : config_(config),
      job_bus_(job_bus),
      shared_(shared),
      streamer_(streamer),
      events_(events),
      log_(std::move(log)),
      group_(config.group) {
  power_requested_ = config.power_on_at_start;
}

void Controller::send(const can::Frame& f) {
  if (job_bus_) job_bus_->send(f);
  if (local_) local_->send(f);
}

void Controller::submit_job(proto::BusJob job) { apply(group_.submit(std::move(job))); }

void Controller::command(const proto::Command& c) { apply(group_.on_command(c)); }

void Controller::own_command(const proto::Command& c) {
  motion::Output out = group_.on_command(c);
  std::erase_if(out.frames, [&](const can::Frame& f) {
    const auto r = proto::decode_reply(f);
    if (!r) return false;
    if (const auto* no = std::get_if<proto::Rejected>(&*r)) {
      log_->warn("{} (the daemon's own command)", proto::to_text(*no));
      return true;
    }
    return std::holds_alternative<proto::Accepted>(*r);
  });
  apply(out);
}

std::int64_t Controller::moving_elapsed(std::int64_t now) const {
  if (shared_.jobs_started.load(std::memory_order_acquire) == starts_before_) return 0;
  if (shared_.started_job.load(std::memory_order_relaxed) != moving_job_) return 0;
  return std::max<std::int64_t>(0, now - shared_.job_start_ns.load(std::memory_order_relaxed));
}

std::int64_t Controller::trajectory_elapsed(std::int64_t now) const {
  if (moving_elapsed(now) == 0) return 0;
  const CommandedState::Snapshot c = shared_.commanded.read();
  if (c.job_id != moving_job_) return 0;
  return std::int64_t{c.index} * config_.cycle_period_ns;
}

void Controller::apply(const motion::Output& out) {
  for (const auto& f : out.frames) send(f);
  for (const auto& a : out.actions) {
    switch (a.kind) {
      case motion::ActionKind::kEnableDrives:
        log_->info("enabling drives");
        shared_.enable.post();
        // Drives that never left operation enabled (a fault of the loop, e.g. an underrun) are
        // news again: the group waits for on_drives_enabled after it asked.
        enabled_seen_ = false;
        break;
      case motion::ActionKind::kDisableDrives:
        log_->info("disabling drives");
        shared_.disable.post();
        enabled_seen_ = false;
        break;
      case motion::ActionKind::kPlan:
        if (out.job) {
          if (a.after != 0) {
            log_->info(
                "job {}: planning {} via points, method {}, buffered: from where job {} ends",
                out.job->id, out.job->request.via_points.rows(), to_string(out.job->request.method),
                a.after);
            buffered_.insert(out.job->id);
          } else {
            log_->info("job {}: planning {} via points, method {}", out.job->id,
                       out.job->request.via_points.rows(), to_string(out.job->request.method));
            buffered_.erase(out.job->id);
          }
          accepted_ns_ = now_;
          accepted_job_ = out.job->id;
          ++plans_outstanding_[out.job->id];
          streamer_.post_plan(out.job->id, out.job->request, a.after);
        }
        break;
      case motion::ActionKind::kStartMotion:
        if (a.job == group_.next_job()) {
          log_->info("job {}: start, right after job {}", a.job, group_.current_job());
          chained_job_ = a.job;
          chained_starts_before_ = shared_.jobs_started.load(std::memory_order_acquire);
        } else {
          log_->info("job {}: start", a.job);
          moving_job_ = a.job;
          starts_before_ = shared_.jobs_started.load(std::memory_order_acquire);
        }
        streamer_.post_start(a.job);
        break;
      case motion::ActionKind::kOverride:
        log_->info("feed override {} %", a.percent);
        streamer_.post_override(a.percent / 100.0);
        break;
      case motion::ActionKind::kHold:
        log_->info("job {}: hold", a.job);
        streamer_.post_hold();
        break;
      case motion::ActionKind::kResume:
        log_->info("job {}: resume", a.job);
        streamer_.post_resume();
        break;
      case motion::ActionKind::kControlledStop:
        log_->info("controlled stop requested");
        stopping_ = true;
        ramp_queued_ = false;
        streamer_.post_stop();
        break;
      case motion::ActionKind::kDiscardPlan:
        if (auto it = plans_outstanding_.find(a.job); it != plans_outstanding_.end()) {
          answers_to_skip_[a.job] += it->second;
          plans_outstanding_.erase(it);
        }
        buffered_.erase(a.job);
        streamer_.post_forget(a.job);
        break;
      case motion::ActionKind::kHome:
        log_->info("homing axes 0x{:X} (CiA 402 mode 6, by the drives)", a.axes);
        homing_pending_ = true;
        homing_since_ = now_;
        homing_expected_ = shared_.homings_ended.load(std::memory_order_acquire) + 1;
        shared_.home_mask.store(a.axes, std::memory_order_release);
        shared_.home.post();
        break;
      case motion::ActionKind::kStopHoming:
        log_->info("homing stopped");
        shared_.stop_homing.post();
        break;
      case motion::ActionKind::kJogStart:
        ++jog_session_;
        jog_since_ = now_;
        if (a.distance_um != 0) {
          log_->info("jog {}: axis {} by {:.3f} mm at up to {:.1f} mm/s", jog_session_,
                     axis_name(a.axis), a.distance_um * 1e-3, std::abs(a.velocity * 0.01));
        } else {
          log_->info("jog {}: axis {} at {:.2f} mm/s", jog_session_, axis_name(a.axis),
                     a.velocity * 0.01);
        }
        shared_.jog_distance.store(a.distance_um * 1e-3, std::memory_order_relaxed);
        shared_.jog_axis.store(a.axis, std::memory_order_relaxed);
        shared_.jog_session.store(jog_session_, std::memory_order_relaxed);
        shared_.jog_velocity.store(a.velocity * 0.01, std::memory_order_relaxed);
        shared_.jog.post();
        break;
      case motion::ActionKind::kJog:
        if (a.velocity * 0.01 != shared_.jog_velocity.load(std::memory_order_relaxed)) {
          log_->info("jog {}: axis {} at {:.2f} mm/s", jog_session_, axis_name(a.axis),
                     a.velocity * 0.01);
        }
        shared_.jog_velocity.store(a.velocity * 0.01, std::memory_order_relaxed);
        shared_.jog.post();
        break;
      case motion::ActionKind::kJogStop:
        log_->info("jog {}: stop ramp", jog_session_);
        shared_.jog_stop.post();
        break;
      case motion::ActionKind::kResetFaults:
        log_->info("fault reset");
        // The latched fault stays "seen" until the RT loop has cleared it, so the stale flag is
        // not taken for a new fault.
        reset_.posted(shared_.faults_cleared.load());
        shared_.fault_reset.post();
        shared_.clear_fault.post();
        break;
    }
  }
}

void Controller::drain_rt_events() {
  using L = spdlog::level::level_enum;
  RtEvent e;
  while (events_.pop(e)) {
    L level = L::info;
    std::string line;
    // One kind per event kind, CANopen event kind and node (bus events: per bus event kind), so
    // that a flood of one kind holds back only that kind.
    std::uint64_t key = (std::uint64_t{static_cast<std::uint8_t>(e.kind)} << 40) |
                        (std::uint64_t{static_cast<std::uint8_t>(e.canopen_kind)} << 32) |
                        (std::uint64_t{e.node} << 24);
    switch (e.kind) {
      case RtEventKind::kCanopen:
        if (e.canopen_kind == canopen::EventKind::kSyncMissed) {
          // Late cycles come in bursts on a loaded machine: count them, log a summary.
          late_cycles_ += e.code;
          continue;
        }
        if (e.canopen_kind == canopen::EventKind::kNodeMissing) {
          // Once when the drive goes missing (the master's retries are not logged): what was
          // seen, and when its boot is tried again (then at once when it is heard).
          level = L::warn;
          line =
              e.detail == 0
                  ? fmt::format("{}: gone (heartbeat lost); boot retried in {:g} s",
                                node_name(e.node), e.code / 1000.0)
                  : fmt::format("{}: not there (SDO timeout at 0x{:04X}:{:02X}); retry in {:g} s",
                                node_name(e.node), e.detail >> 8, e.detail & 0xFF, e.code / 1000.0);
          break;
        }
        if (e.canopen_kind == canopen::EventKind::kBootDone) {
          line = fmt::format("{} booted", node_name(e.node));
          break;
        }
        level = fault_code(e.canopen_kind) ? L::warn : L::info;
        line = fmt::format("canopen: {} node {} code 0x{:X} detail 0x{:X}",
                           canopen::to_string(e.canopen_kind), e.node, e.code, e.detail);
        break;
      case RtEventKind::kBusEvent:
        key |= e.code;
        level = L::warn;
        line = fmt::format("CAN bus event {} detail 0x{:X}",
                           can::to_string(static_cast<can::BusEventKind>(e.code)), e.detail);
        break;
      case RtEventKind::kUnderrun:
        level = L::err;
        line = e.detail == 0
                   ? fmt::format(
                         "setpoint ring empty during a move: the job is over, the axes stop on a "
                         "jerk-limited ramp of {} ms from the last setpoint",
                         e.code)
                   : std::string(
                         "setpoint ring empty during a move: no stop ramp within the limits from "
                         "the last setpoint; the drives were told to quick-stop");
        break;
      case RtEventKind::kDiscarded:
        level = L::warn;
        line = fmt::format("job {}: {} setpoints that came after the underrun dropped (never sent)",
                           e.detail, e.code);
        break;
      case RtEventKind::kOverrun:
        level = L::err;
        line = e.detail == 0
                   ? fmt::format("RT loop late in {} consecutive cycles: a fault", e.code)
                   : fmt::format("RT loop woke {} us after its deadline: a fault", e.code);
        break;
      case RtEventKind::kJobStarted:
        if (!(e.detail & kStopRamp) && buffered_.erase(e.code) > 0 && last_end_ns_ > 0) {
          // A buffered job: how many cycles went by without a setpoint since the job ahead ended.
          const std::int64_t idle =
              std::max<std::int64_t>(0, (e.time_ns - last_end_ns_ + config_.cycle_period_ns / 2) /
                                                config_.cycle_period_ns -
                                            1);
          buffered_idle_.push_back(idle);
          line = fmt::format(
              "job {}: first setpoint on the bus {} idle cycles after job {}'s last (buffered{})",
              e.code, idle, last_end_job_,
              idle == 0 ? "" : ": planned too late, the axes stood still meanwhile");
          if (e.code == accepted_job_) accepted_ns_ = 0;
        } else if (!(e.detail & kStopRamp) && e.code == accepted_job_ && accepted_ns_ > 0) {
          // Acceptance to first setpoint: planning time plus the cycles until the loop took it.
          line = fmt::format(
              "job {}: first setpoint on the bus {:.3f} ms after the job was accepted "
              "(planning {:.3f} ms)",
              e.code, (e.time_ns - accepted_ns_) * 1e-6, last_planning_ms_);
          accepted_ns_ = 0;
        } else {
          line = fmt::format("job {}: first setpoint on the bus{}", e.code,
                             (e.detail & kStopRamp) ? " (stop ramp)" : "");
        }
        break;
      case RtEventKind::kJobFinished:
        if (!(e.detail & kStopRamp)) {
          last_end_ns_ = e.time_ns;
          last_end_job_ = e.code;
        }
        line = fmt::format("job {}: last setpoint on the bus{}", e.code,
                           (e.detail & kStopRamp) ? " (stop ramp)" : "");
        break;
      case RtEventKind::kTargetOutOfRange:
        key |= e.code;
        level = L::err;
        line = fmt::format("setpoint of axis {} does not fit the drive's position range: held",
                           e.code);
        break;
      case RtEventKind::kDrivesEnabled:
        line = "drives in operation enabled";
        break;
      case RtEventKind::kDrivesDisabled:
        line = "drives left operation enabled";
        break;
      case RtEventKind::kImplausiblePosition:
        level = L::err;
        line = fmt::format(
            "node {}: actual position {:.3f} mm from the last one known, more than the axis can "
            "have moved: not enabled (a fault); RESET takes the positions as they are",
            e.node, e.code / 1000.0);
        break;
      case RtEventKind::kSkew:
        level = L::err;
        line = fmt::format(
            "nodes {} and {}: {:.3f} mm apart, beyond the skew window of their dual-drive axis: "
            "a fault",
            e.detail >> 24, (e.detail >> 16) & 0xFF, e.code / 1000.0);
        break;
      case RtEventKind::kBusErrorPassive:
        level = L::err;
        line = fmt::format("CAN controller error passive for {} ms: a fault", e.code);
        break;
    }
    std::uint64_t held = 0;
    if (!limiter_.allow(key, now_, line, &held)) continue;
    if (held > 0) line += fmt::format(" ({} more like it held back)", held);
    log_->log(level, "{}", line);
  }
  limiter_.flush(now_, [&](const std::string& last, std::uint64_t n) {
    log_->warn("{} more like \"{}\" held back in the last second", n, last);
  });
  // The queues the RT thread reports through drop when full (it never waits): say so.
  const std::uint64_t lost = events_.dropped() + shared_.master_events_dropped.load();
  if (lost != events_lost_logged_ && now_ >= next_lost_log_) {
    log_->warn(
        "RT events lost (queues full): {} from the loop, {} from the CANopen master (totals)",
        events_.dropped(), shared_.master_events_dropped.load());
    events_lost_logged_ = lost;
    next_lost_log_ = now_ + 1'000'000'000;
  }
}

void Controller::drain_streamer() {
  while (auto e = streamer_.poll_event()) {
    if (e->kind == StreamerEventKind::kPlanned || e->kind == StreamerEventKind::kPlanFailed) {
      if (auto it = answers_to_skip_.find(e->job_id); it != answers_to_skip_.end()) {
        if (--it->second == 0) answers_to_skip_.erase(it);
        continue;  // the answer to a plan discarded meanwhile (the streamer forgot the plan)
      }
      if (auto it = plans_outstanding_.find(e->job_id);
          it != plans_outstanding_.end() && --it->second == 0) {
        plans_outstanding_.erase(it);
      }
    }
    switch (e->kind) {
      case StreamerEventKind::kPlanned: {
        last_planning_ms_ = e->planning_ms;
        // COMMIT checked a lower bound of the duration; the plan gives the duration itself.
        if (auto v = proto::check_planned_duration(e->total_time,
                                                   config_.group.assembler.machine.caps)) {
          log_->warn("job {}: plan refused: {}", e->job_id, v->message);
          streamer_.post_forget(e->job_id);
          motion::PlanOutcome o;
          o.result = v->code;
          apply(group_.on_plan_done(static_cast<std::uint8_t>(e->job_id), o));
          break;
        }
        log_->info(
            "job {}: planned, {:.4f} s, {} virtual via points, {} evaluations, {:.2f} ms{}{}{}",
            e->job_id, e->total_time, e->virtual_points, e->evaluations, e->planning_ms,
            budget_text(e->windowed_budget), e->budget_exhausted ? ", budget exhausted" : "",
            e->prepended_start ? " (starts from the current position)" : "");
        if (!e->residuals.empty()) {
          log_->info("job {}: residual vibration predicted: {}", e->job_id,
                     residual_line(*e, config_.group.assembler.residual_tolerance));
        }
        if (e->approach_s > 0.0) {
          log_->info(
              "job {}: cyclic, away from the gantry: it first moves to its first via point, an "
              "approach of {:.4f} s from rest to rest (in the total time), then runs its cycles",
              e->job_id, e->approach_s);
        }
        motion::PlanOutcome o;
        o.total_time_s = e->total_time;
        motion::FeedHeadroom feed;
        feed.max_percent = static_cast<std::uint8_t>(
            std::clamp(std::floor(e->feed.max_rate * 100.0 + 1e-9), 0.0, 150.0));
        feed.axis = static_cast<std::uint8_t>(e->feed.axis);
        feed.bound = static_cast<std::uint8_t>(e->feed.bound);
        log_->info(
            "job {}: feed override up to {} % (above, the machine's {} on axis {} would "
            "leave no headroom for its ramps){}",
            e->job_id, feed.max_percent, motion::to_string(e->feed.bound), axis_name(e->feed.axis),
            feed.max_percent < 100 ? "; at 100 % it runs as planned, and a hold waits for a "
                                     "stretch of path with headroom"
                                   : "");
        apply(group_.on_plan_done(static_cast<std::uint8_t>(e->job_id), o, feed));
        break;
      }
      case StreamerEventKind::kPlanFailed: {
        log_->warn("job {}: plan refused: {}", e->job_id, e->message);
        motion::PlanOutcome o;
        o.result = plan_error(e->code);
        apply(group_.on_plan_done(static_cast<std::uint8_t>(e->job_id), o));
        break;
      }
      case StreamerEventKind::kStartRefused:
        log_->warn("job {}: start refused: {}", e->job_id, e->message);
        apply(group_.on_fault(proto::FaultCode::kEnableFailed, 0, 0));
        break;
      case StreamerEventKind::kStreaming:
        break;
      case StreamerEventKind::kStreamed:
        break;
      case StreamerEventKind::kFeedChanged:
        if (e->at_end) {
          log_->info(
              "job {}: {} from job time {:.3f} s, at rest after {:.3f} s: no stretch of its path "
              "before the end leaves headroom for a ramp, so it comes to rest at its own end "
              "(job time {:.3f} s; searched in {:.2f} ms)",
              e->job_id, e->message, e->total_time, e->wait_s, e->ramp_from, e->search_ms);
        } else if (e->local) {
          log_->info(
              "job {}: {} from job time {:.3f} s, at {:.0f} % after {:.3f} s: on at {:.0f} % for "
              "{:.3f} s to job time {:.3f} s, where the path ahead leaves headroom, then feed "
              "{:.0f} % -> {:.0f} % in {:.3f} s (searched in {:.2f} ms)",
              e->job_id, e->message, e->total_time, e->rate_to * 100.0, e->wait_s + e->ramp_s,
              e->rate_from * 100.0, e->wait_s, e->ramp_from, e->rate_from * 100.0,
              e->rate_to * 100.0, e->ramp_s, e->search_ms);
        } else {
          log_->info("job {}: {}: feed {:.0f} % -> {:.0f} % in {:.3f} s, from job time {:.3f} s{}",
                     e->job_id, e->message, e->rate_from * 100.0, e->rate_to * 100.0, e->ramp_s,
                     e->total_time,
                     e->climb ? " (the plan's highest rate; on to 100 % where the path ahead "
                                "leaves headroom)"
                              : "");
        }
        break;
      case StreamerEventKind::kFeedRefused:
        log_->warn("job {}: {}", e->job_id, e->message);
        break;
      case StreamerEventKind::kStopRampQueued:
        log_->info("job {}: stop ramp of {:.3f} s queued", e->job_id, e->total_time);
        ramp_queued_ = true;
        break;
      case StreamerEventKind::kStopFailed:
        // No controlled stop: the drives' own quick stop (0x6040 = 0x02), and the group leaves
        // Stopping for ErrorStop, so the operator sees why and resets.
        log_->error("job {}: no stop ramp: {}; the drives are told to quick-stop (0x6040)",
                    e->job_id, e->message);
        ramp_queued_ = false;
        shared_.quick_stop.post();
        if (group_.state() != motion::State::kErrorStop) {
          apply(group_.on_fault(proto::FaultCode::kStopFailed, 0xFF, 0));
        }
        break;
    }
  }
}

std::string Controller::node_name(std::uint8_t node) const {
  for (std::size_t a = 0; a < config_.axis_nodes.size(); ++a) {
    const bool second = a < config_.second_nodes.size() && config_.second_nodes[a] == node;
    if ((config_.axis_nodes[a] == node || second) && a < config_.axis_names.size()) {
      return fmt::format("node {} (axis {})", node, config_.axis_names[a]);
    }
  }
  return fmt::format("node {}", node);
}

void Controller::watch_motion(std::int64_t now) {
  const bool enabled = shared_.enabled.load(std::memory_order_acquire);
  // The RT thread publishes `booted` and the missing mask at different points of its cycle: the
  // own POWER waits until both say every drive is configured (else it would be refused with
  // drives_missing and the request lost), and the group sees the mask of this very moment.
  const auto missing = shared_.drives_missing.load(std::memory_order_acquire);
  if (shared_.booted.load() && missing == 0 && power_requested_ && !enabled_seen_ && !fault_seen_ &&
      group_.state() == motion::State::kDisabled) {
    group_.set_drives_missing(0);
    power_requested_ = false;
    own_command(proto::Power{true});
  }
  if (!enabled) {
    enabled_seen_ = false;  // a fault, a reboot or a disable: the next enable is news again
  } else if (!enabled_seen_) {
    enabled_seen_ = true;
    apply(group_.on_drives_enabled());
  }
  // The clear a RESET posted has been served: a fault latched after it is news.
  if (reset_.served(shared_.faults_cleared.load(std::memory_order_acquire))) fault_seen_ = false;
  if (shared_.fault.load(std::memory_order_acquire) && !fault_seen_) {
    fault_seen_ = true;
    ++faults_;
    const FaultName name = fault_name(static_cast<FaultSource>(shared_.fault_source.load()),
                                      shared_.fault_kind.load());
    const std::uint32_t node = shared_.fault_node.load();
    // The axis the configuration gives the node; FF when the fault names no drive (the bus).
    std::uint8_t axis = 0xFF;
    for (std::size_t a = 0; a < config_.axis_nodes.size(); ++a) {
      const bool second = a < config_.second_nodes.size() && config_.second_nodes[a] == node;
      if (node != 0 && (config_.axis_nodes[a] == node || second)) {
        axis = static_cast<std::uint8_t>(a);
      }
    }
    const std::uint32_t detail = shared_.fault_detail.load();
    if (name.code == proto::FaultCode::kHomingFailed) {
      log_->error("fault: homing failed on node {} (axis {}): {} (detail {}): ErrorStop", node,
                  axis == 0xFF ? std::string("?") : axis_name(axis), homing_failure_text(detail),
                  detail);
    } else if (name.code == proto::FaultCode::kSkew) {
      log_->error(
          "fault: skew on axis {}: nodes {} and {} {:.3f} mm apart, beyond its window: "
          "ErrorStop",
          axis == 0xFF ? std::string("?") : axis_name(axis), detail >> 24, (detail >> 16) & 0xFF,
          shared_.fault_code.load() / 1000.0);
    } else if (node == 0) {
      log_->error("fault: {} (code 0x{:X}, detail 0x{:X}): ErrorStop", name.text,
                  shared_.fault_code.load(), detail);
    } else {
      log_->error("fault: {} on node {} (axis {}, code 0x{:X}, detail 0x{:X}): ErrorStop",
                  name.text, node, axis == 0xFF ? std::string("?") : axis_name(axis),
                  shared_.fault_code.load(), detail);
    }
    apply(group_.on_fault(name.code, axis, detail, moving_elapsed(now)));
  }
  group_.set_homed(static_cast<std::uint8_t>(shared_.homed.load(std::memory_order_relaxed)));
  if (homing_pending_ &&
      shared_.homings_ended.load(std::memory_order_acquire) >= homing_expected_) {
    homing_pending_ = false;
    log_->info("homing over after {:.3f} s: homed axes 0x{:X}", (now - homing_since_) * 1e-9,
               shared_.homed.load());
    apply(group_.on_homing_done(now - homing_since_));
  }
  if (group_.jogging() &&
      shared_.jog_ended_session.load(std::memory_order_acquire) == jog_session_) {
    const auto why = static_cast<proto::JogEnd>(shared_.jog_end.load(std::memory_order_relaxed));
    const CommandedState::Snapshot at = shared_.commanded.read();
    log_->info("jog {}: axis {} {} at {:.3f} mm after {:.3f} s", jog_session_,
               axis_name(group_.jog_axis()), proto::to_string(why), at.position[group_.jog_axis()],
               (now - jog_since_) * 1e-9);
    apply(group_.on_jog_done(why, now - jog_since_));
  }
  const std::uint32_t finished_count = shared_.finished_count.load(std::memory_order_acquire);
  const std::uint32_t finished = shared_.finished_job.load(std::memory_order_relaxed);
  const bool ramp_ended = (shared_.finished_flags.load(std::memory_order_relaxed) & kStopRamp) != 0;
  // DONE completed: the job's own duration (its last setpoint's index x period: a job buffered
  // behind it may be moving already); stopped, aborted, faulted: from its first setpoint on the
  // bus to now (the end of its stop ramp).
  const std::int64_t own = std::int64_t{shared_.finished_index.load(std::memory_order_relaxed)} *
                           config_.cycle_period_ns;
  const std::int64_t elapsed = moving_elapsed(now);
  const bool moving = shared_.moving.load();
  if (finished_count != finished_seen_ && !stopping_) {
    // Two ends since the last pass (a short buffered job ended too): the first was the current
    // job's, which ran its planned time.
    if (finished_count - finished_seen_ > 1 && group_.next_job() == finished &&
        group_.current_job() != finished) {
      const motion::Output o = group_.on_motion_done(group_.current_job(), moving_elapsed(now));
      apply(o);
      moving_job_ = chained_job_;
      starts_before_ = chained_starts_before_;
      chained_job_ = 0;
    }
    finished_seen_ = finished_count;
    last_done_ = static_cast<std::uint8_t>(finished);
    const bool was_current = group_.current_job() == finished;
    apply(group_.on_motion_done(static_cast<std::uint8_t>(finished), own));
    if (was_current) {
      // The buffered job, if it was started, is the one moving now.
      moving_job_ = chained_job_ != 0 && group_.current_job() == chained_job_ ? chained_job_ : 0;
      starts_before_ = chained_starts_before_;
      chained_job_ = 0;
    }
  } else if (finished_count != finished_seen_ &&
             (ramp_ended || (!moving && !streamer_.streaming()))) {
    // Under a stop, the end that counts is the stop ramp's (or the job's own, when it ended
    // before a ramp could be queued); the end of a job whose buffered successor's ramp is still
    // to come is not (it is looked at again when the next end comes).
    finished_seen_ = finished_count;
    last_done_ = static_cast<std::uint8_t>(finished);
    stopping_ = false;
    apply(group_.on_stop_done(elapsed));
    moving_job_ = chained_job_ = 0;
  } else if (stopping_ && !ramp_queued_ && !streamer_.streaming() && !moving) {
    // Nothing was moving when the stop came (or the job ended first): stopped already.
    finished_seen_ = finished_count;
    stopping_ = false;
    apply(group_.on_stop_done(elapsed));
  }
  if (now >= next_status_) {
    // PROGRESS goes with STATUS on this timer, not on the job's start; its elapsed time is the
    // job's own from its first setpoint on the bus (0 until it went out, never the job before's).
    next_status_ = now + config_.status_period_ns;
    send(proto::encode_reply(group_.status(), config_.group.ids.reply()));
    // PROGRESS: real time since the first setpoint, percent along the planned time (the two
    // differ under a feed override or a hold).
    const std::int64_t real_ns = trajectory_elapsed(now);
    const auto path_ns =
        real_ns == 0 ? 0 : static_cast<std::int64_t>(shared_.commanded.read().t * 1e9);
    const std::int64_t shown_ns = group_.jogging() ? now - jog_since_ : real_ns;
    if (auto p = group_.progress(shown_ns, path_ns)) send(*p);
  }
}

// What the sockets could not send at once (a full interface queue: ENOBUFS, or a full socket
// buffer), what they dropped, and what was lost on receive: totals, logged when they changed, at
// most once a second, so a flooded or blocked bus shows in the log without flooding it.
void Controller::log_bus_counters(std::int64_t now) {
  if (now < next_bus_log_) return;
  const can::BusCounters jobs = job_bus_ ? job_bus_->counters() : can::BusCounters{};
  const std::uint64_t c[8] = {shared_.tx_queued.load(std::memory_order_relaxed),
                              shared_.tx_enobufs.load(std::memory_order_relaxed),
                              shared_.tx_dropped.load(std::memory_order_relaxed),
                              shared_.rx_overflow.load(std::memory_order_relaxed),
                              jobs.queued,
                              jobs.enobufs,
                              jobs.dropped,
                              jobs.rx_overflow};
  bool changed = false;
  for (int i = 0; i < 8; ++i) changed = changed || c[i] != bus_logged_[i];
  if (!changed) return;
  next_bus_log_ = now + 1'000'000'000;
  if (c[0] != bus_logged_[0] || c[1] != bus_logged_[1] || c[2] != bus_logged_[2] ||
      c[3] != bus_logged_[3]) {
    log_->warn("CAN TX (CANopen): {} frames queued, {} ENOBUFS, {} dropped; RX: {} lost (totals)",
               c[0], c[1], c[2], c[3]);
  }
  if (c[4] != bus_logged_[4] || c[5] != bus_logged_[5] || c[6] != bus_logged_[6] ||
      c[7] != bus_logged_[7]) {
    log_->warn("CAN TX (jobs): {} frames queued, {} ENOBUFS, {} dropped; RX: {} lost (totals)",
               c[4], c[5], c[6], c[7]);
  }
  for (int i = 0; i < 8; ++i) bus_logged_[i] = c[i];
}

bool Controller::stop_in_progress() const {
  return stopping_ || streamer_.streaming() || shared_.moving.load(std::memory_order_acquire);
}

void Controller::run_once(std::int64_t now) {
  now_ = now;
  // Before any command of this pass: POWER, START and HOME see which drives are there.
  group_.set_drives_missing(
      static_cast<std::uint8_t>(shared_.drives_missing.load(std::memory_order_acquire)));
  if (trace_queue_ && trace_) trace_->drain(*trace_queue_);
  if (late_cycles_ != late_logged_ && now >= next_late_log_) {
    log_->warn("RT loop: {} SYNC periods missed so far (late wake-ups)", late_cycles_);
    late_logged_ = late_cycles_;
    next_late_log_ = now + 1'000'000'000;
  }
  if (job_bus_) {
    // A RESET held while the fault's controlled stop ran (motion/fault_reset.hpp says why).
    if (auto held = reset_.release(stop_in_progress(), now)) {
      if (held->stop_still_running) {
        log_->warn("controlled stop still not over after 10 s: RESET taken anyway");
      } else {
        log_->info("controlled stop over: RESET taken");
      }
      apply(group_.on_frame(held->frame, held->origin));
    }
    // A JOG is refused when its axis stands outside its soft limits: where the axes are now.
    const CommandedState::Snapshot here = shared_.commanded.read();
    std::array<double, proto::kMaxAxes> positions{};
    std::copy(std::begin(here.position), std::end(here.position), positions.begin());
    group_.set_positions(positions);
    // The bus's frames, then the control socket's, each in its order.
    while (!reset_.holding()) {
      motion::Origin origin = motion::Origin::kBus;
      std::optional<can::Frame> frame;
      if (auto f = job_bus_->receive()) {
        frame = f->frame;
      } else if (local_) {
        frame = local_->receive(now);
        origin = motion::Origin::kLocal;
      }
      if (!frame) break;
      if (frame->id != config_.group.ids.command()) continue;
      if (reset_.on_frame(*frame, origin, group_.state(), stop_in_progress(), now) ==
          motion::FaultReset::Decision::kHold) {
        log_->info("RESET held until the controlled stop has ended");
        break;
      }
      apply(group_.on_frame(*frame, origin));
    }
    job_bus_->flush();
  }
  drain_rt_events();
  drain_streamer();
  watch_motion(now);
  log_bus_counters(now);
  if (job_bus_) job_bus_->flush();
  if (local_) local_->flush();
}

}  // namespace gantry::runtime
