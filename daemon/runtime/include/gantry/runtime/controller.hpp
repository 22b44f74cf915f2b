#pragma once
// The housekeeping thread's work, one call at a time: job-protocol frames from the bus into the
// motion state machine, its actions out to the RT loop and the planner thread, their outcomes
// back in, status and progress frames out, RT events into the log. Normal priority; it is the
// only place that talks to spdlog about the RT loop.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "gantry/can/bus.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/motion/fault_reset.hpp"
#include "gantry/runtime/control_socket.hpp"
#include "gantry/runtime/log_limiter.hpp"
#include "gantry/runtime/rt_event.hpp"
#include "gantry/runtime/rt_shared.hpp"
#include "gantry/runtime/streamer.hpp"
#include "gantry/runtime/trace_store.hpp"

namespace spdlog {
class logger;
}

namespace gantry::runtime {

namespace motion = daemon::motion;

struct ControllerConfig {
  motion::AxisGroupSettings group;
  std::int64_t cycle_period_ns = 1'000'000;
  std::int64_t status_period_ns = 250'000'000;
  bool power_on_at_start = false;        // demo: enable the drives once they are booted
  std::vector<std::uint8_t> axis_nodes;  // node id of each axis (0 = x): FAULT names the axis
  std::vector<std::string> axis_names;   // the configuration's names, for the log
  // Per axis: the node of its second drive (a dual-drive axis), 0 if it has one.
  std::vector<std::uint8_t> second_nodes;
};

class Controller {
 public:
  Controller(const ControllerConfig& config, can::Bus* job_bus, RtShared& shared,
             Streamer& streamer, RtEventQueue& events, std::shared_ptr<spdlog::logger> log);

  // One pass at time `now`: never blocks.
  void run_once(std::int64_t now);

  // The local control socket (none by default): its commands are taken like the bus's, with
  // no [access] restriction, and every reply goes to its clients too.
  void set_local(ControlSocket* local) { local_ = local; }
  // The job trace: every pass moves what the RT loop pushed into `queue` into `store`.
  void set_trace(SetpointTrace* queue, TraceStore* store) {
    trace_queue_ = queue;
    trace_ = store;
  }

  // A job from a job file, as if it had been committed on the bus.
  void submit_job(daemon::protocol::BusJob job);
  // A command as if it had arrived on the bus (tests, the demo).
  void command(const daemon::protocol::Command& c);
  // A command of the daemon's own (SIGTERM's ABORT and POWER off, power on at start): nobody
  // sent it, so no ACCEPTED goes on the bus (a refusal is logged); its effects (DONE, STATUS) do.
  void own_command(const daemon::protocol::Command& c);

  motion::State state() const { return group_.state(); }
  const motion::AxisGroup& group() const { return group_; }
  // Set by the last finished job: how it ended.
  std::optional<std::uint8_t> last_done_job() const { return last_done_; }
  std::uint64_t faults_seen() const { return faults_; }
  // Per job that was buffered behind another (PLCopen "buffered"), in order: the cycles without
  // a setpoint between the last setpoint of the job ahead and its own first one (0: the next
  // cycle; more when it was committed too late to be planned before the job ahead ended).
  const std::vector<std::int64_t>& buffered_idle_cycles() const { return buffered_idle_; }

 private:
  void apply(const motion::Output& out);
  void send(const can::Frame& f);
  void drain_rt_events();
  void drain_streamer();
  void watch_motion(std::int64_t now);
  void log_bus_counters(std::int64_t now);
  // "node 3 (axis z)"
  std::string node_name(std::uint8_t node) const;
  // The controlled stop a fault or STOP started is still running (queued or on the bus).
  bool stop_in_progress() const;
  // How long the job started last has been on the bus: from its first setpoint, 0 until then.
  std::int64_t moving_elapsed(std::int64_t now) const;
  // How long the moving job has been on the bus by its own setpoints: the last one's index x
  // period (the clock DONE completed uses, so PROGRESS never runs ahead of it when cycles come
  // late). The index counts real cycles, so under a feed override or a hold this is real time.
  std::int64_t trajectory_elapsed(std::int64_t now) const;

  ControllerConfig config_;
  can::Bus* job_bus_;
  ControlSocket* local_ = nullptr;
  SetpointTrace* trace_queue_ = nullptr;
  TraceStore* trace_ = nullptr;
  RtShared& shared_;
  Streamer& streamer_;
  RtEventQueue& events_;
  std::shared_ptr<spdlog::logger> log_;
  motion::AxisGroup group_;

  bool power_requested_ = false;
  bool enabled_seen_ = false;
  bool fault_seen_ = false;
  // A HOME handed to the RT loop: over when homings_ended reaches homing_expected_.
  bool homing_pending_ = false;
  std::uint32_t homing_expected_ = 0;
  std::int64_t homing_since_ = 0;
  std::uint8_t moving_job_ = 0;
  std::uint32_t starts_before_ = 0;  // jobs_started when moving_job_ was started
  // The job started to follow moving_job_ (buffered), and jobs_started when it was.
  std::uint8_t chained_job_ = 0;
  std::uint32_t chained_starts_before_ = 0;
  // Plans posted and not answered yet, per job, and answers to skip: those of plans discarded
  // before they came (a job planned again under the same id must not take the old answer).
  std::map<std::uint32_t, int> plans_outstanding_, answers_to_skip_;
  std::set<std::uint32_t> buffered_;  // jobs planned to follow another, until their first setpoint
  std::int64_t last_end_ns_ = 0;      // when the last setpoint of a job (not a ramp) went out
  std::uint32_t last_end_job_ = 0;
  std::vector<std::int64_t> buffered_idle_;
  bool stopping_ = false;
  bool ramp_queued_ = false;
  std::uint32_t finished_seen_ = 0;
  std::int64_t next_status_ = 0;
  std::optional<std::uint8_t> last_done_;
  std::uint64_t faults_ = 0;
  std::uint64_t late_cycles_ = 0, late_logged_ = 0;
  std::int64_t next_late_log_ = 0;
  // The held-RESET rule and whether the posted fault reset is done (motion/fault_reset.hpp).
  motion::FaultReset reset_;
  // Bus counters last logged (CANopen socket: queued, ENOBUFS, dropped, RX overflow; then the
  // job socket's), and when they may be logged next.
  std::uint64_t bus_logged_[8] = {};
  std::int64_t next_bus_log_ = 0;
  std::int64_t now_ = 0;
  LogLimiter limiter_;  // event and error-frame lines: 5 per kind and second, the rest counted
  std::uint64_t events_lost_logged_ = 0;
  std::int64_t next_lost_log_ = 0;
  std::int64_t accepted_ns_ = 0;  // when the job now planning was accepted
  std::uint32_t accepted_job_ = 0;
  double last_planning_ms_ = 0.0;
  // The jog session handed to the RT loop last (RtShared::jog_session), and when it started.
  std::uint32_t jog_session_ = 0;
  std::int64_t jog_since_ = 0;
};

}  // namespace gantry::runtime
