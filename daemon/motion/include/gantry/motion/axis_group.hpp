#pragma once
// The daemon's motion state machine, after the PLCopen axis-group diagram: Disabled, Standstill,
// Planning, DiscreteMotion / ContinuousMotion, Stopping, ErrorStop, Homing. Pure: commands (decoded
// job protocol frames) and events from the runtime (drives enabled, plan done, motion done, fault)
// go in; the new state, reply frames and actions for the runtime come out. It owns the job
// assembler and a bounded queue of committed jobs. Transition table: docs/architecture.md, "State
// machine".

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/protocol/bus_access.hpp"
#include "gantry/protocol/bus_job.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/ids.hpp"
#include "gantry/protocol/job_assembler.hpp"
#include "gantry/protocol/reply.hpp"

namespace gantry::daemon::motion {

using State = protocol::StateCode;

enum class ActionKind {
  kEnableDrives,    // run the CiA 402 enable sequence on every drive; answer with on_drives_enabled
  kDisableDrives,   // disable voltage on every drive
  kPlan,            // plan Output::job on the planner thread; answer with on_plan_done. With
                    // `after` set: from where job `after` (moving now) ends, not from where the
                    // axes are (the job is buffered behind it)
  kStartMotion,     // stream the plan of `job`; answer with on_motion_done. While another job
                    // moves: right behind that job's last setpoint, in the next cycle
  kControlledStop,  // replace the rest of the motion by a controlled stop; answer on_stop_done
  kDiscardPlan,     // the plan (or the planning) of `job` is no longer wanted
  kResetFaults,     // fault-reset the drives (rising edge of controlword bit 7)
  kOverride,        // the feed override is now `percent` (0..150): the moving job ramps to it
                    // (clamped to its headroom) unless held, later jobs start at it
  kHold,            // ramp the feed of the moving motion to 0 along its path (MC_Halt)
  kResume,          // ramp the held motion back to the override in force
  kHome,            // home the drives of `axes` (CiA 402 mode 6); answer with on_homing_done
  kStopHoming,      // interrupt every homing drive; it ends with on_homing_done too
  kJogStart,        // a new jog of `axis` from rest at `velocity` (by `distance_um` if not 0),
                    // in the RT loop; it ends with on_jog_done
  kJog,             // the jog's new commanded `velocity` (also the dead-man's refresh)
  kJogStop,         // the jog's stop ramp (STOP, ABORT, a fault); it ends with on_jog_done too
};

struct Action {
  ActionKind kind = ActionKind::kEnableDrives;
  std::uint8_t job = 0;
  std::uint8_t after = 0;     // kPlan only: the moving job this one is planned to follow (0: none)
  std::uint8_t percent = 0;   // kOverride only
  std::uint8_t axes = 0;      // kHome only: bit a = axis a
  std::uint8_t axis = 0;      // kJogStart, kJog: the jogging axis
  std::int32_t velocity = 0;  // kJogStart, kJog: 0.01 mm/s, signed
  std::int32_t distance_um = 0;  // kJogStart: a jog by distance [um], signed (0: by velocity)
  bool operator==(const Action&) const = default;
};

struct Output {
  std::vector<can::Frame> frames;       // replies to put on the bus, in order
  std::vector<Action> actions;          // for the runtime, in order
  std::optional<protocol::BusJob> job;  // the job to plan when actions hold kPlan
};

struct AxisGroupSettings {
  protocol::ProtocolIds ids;
  protocol::AssemblerSettings assembler;
  int queue_length = 4;              // committed jobs waiting behind the current one
  protocol::BusAccess bus_access;    // what frames from the bus may do
  std::uint8_t homing_required = 0;  // axes with require_homing (bit a = axis a)
};

// Where a command frame came from: the CAN bus (anyone; [access] decides what it may do) or the
// local control socket (peers checked when they connect: everything).
enum class Origin { kBus, kLocal };

// How far the feed of a planned job may be raised (motion/feed_rate.hpp, FeedEnvelope): the
// highest override its ramps may reach, and the axis and quantity (FeedBound) that set it.
struct FeedHeadroom {
  std::uint8_t max_percent = 150;
  std::uint8_t axis = 0;
  std::uint8_t bound = 0;
  bool operator==(const FeedHeadroom&) const = default;
};

struct PlanOutcome {
  protocol::ProtocolError result = protocol::ProtocolError::kOk;
  double total_time_s = 0.0;
  bool budget_exhausted = false;
};

class AxisGroup {
 public:
  explicit AxisGroup(AxisGroupSettings settings);

  State state() const { return state_; }
  // The job planning, planned (waiting for START), moving or stopping; 0 = none.
  std::uint8_t current_job() const { return current_ ? current_->id : 0; }
  // The job buffered behind the moving one (PLCopen "buffered"): planned, or being planned,
  // from where the moving job ends, and started right behind it once planned; 0 = none.
  std::uint8_t next_job() const { return next_ ? next_->id : 0; }
  // Whether next_job() has been handed to the runtime to follow the moving job (kStartMotion).
  bool next_started() const { return next_ && next_started_; }
  // Committed jobs waiting behind the current one, the buffered one included.
  int queued() const { return waiting(); }
  const protocol::JobAssembler& assembler() const { return assembler_; }

  // A command frame; frames on other ids than the command id are ignored. From the bus, the
  // command must be allowed by the settings' bus_access.
  Output on_frame(const can::Frame& frame, Origin origin = Origin::kBus);
  // A decoded command (the same path as on_frame without the decoding).
  Output on_command(const protocol::Command& command);
  // A job from elsewhere (a job file handed to the daemon): queued as if committed on the bus.
  Output submit(protocol::BusJob job);

  // Events from the runtime.
  Output on_drives_enabled();
  // `feed`: how far the planned job's feed may be raised (its override clamp).
  Output on_plan_done(std::uint8_t job, const PlanOutcome& outcome, const FeedHeadroom& feed = {});
  // Every drive of the HOME is done or failed (a failure also comes as on_fault, first).
  Output on_homing_done(std::int64_t elapsed_ns);
  // The runtime's homed flags (bit a = axis a homed), as they change.
  void set_homed(std::uint8_t mask) { homed_ = mask; }
  // The runtime's drives that are not configured (bit a = axis a): POWER on, START and HOME are
  // refused (drives_missing) while any is, and STATUS says WaitingForDrives when Disabled.
  void set_drives_missing(std::uint8_t mask) { missing_ = mask; }
  std::uint8_t drives_missing() const { return missing_; }
  // The runtime's commanded position of every axis [mm], as it changes: a JOG is refused when
  // its axis stands outside its soft limits (or at one, jogging outwards).
  void set_positions(const std::array<double, protocol::kMaxAxes>& mm) { positions_ = mm; }
  // The RT loop's jog is over, the axis at rest; `why` as the loop saw it (kAtRest, kDeadman,
  // kSoftLimit; a STOP, ABORT or fault the group asked for is known here already).
  Output on_jog_done(protocol::JogEnd why, std::int64_t elapsed_ns);
  // Jogging, or on the stop ramp that ends a jog.
  bool jogging() const { return jogging_; }
  std::uint8_t jog_axis() const { return jog_axis_; }
  std::uint8_t homed() const { return homed_; }
  Output on_motion_done(std::uint8_t job, std::int64_t elapsed_ns);
  Output on_stop_done(std::int64_t elapsed_ns);
  // `elapsed_ns`: how long the moving job had been moving (its DONE faulted says so).
  Output on_fault(protocol::FaultCode code, std::uint8_t axis, std::uint32_t detail,
                  std::int64_t elapsed_ns = 0);

  // The PROGRESS frame for the moving job, `elapsed_ns` (real time) after it started, at
  // `trajectory_ns` along its planned time (percent = path progress; the two differ under a feed
  // override or a hold; -1: the same as elapsed_ns); nothing when no job moves. The runtime
  // sends it every status period.
  std::optional<can::Frame> progress(std::int64_t elapsed_ns,
                                     std::int64_t trajectory_ns = -1) const;
  // The feed override percent in force: the moving (or held) job's, clamped to its headroom;
  // the commanded one when nothing moves.
  std::uint8_t override_in_force() const;
  protocol::StatusReply status() const;
  // The STATUS reply frame, for the runtime's periodic status.
  can::Frame status_frame() const { return encode_reply(status(), settings_.ids.reply()); }

 private:
  enum class Phase { kPlanning, kPlanned, kMoving, kStopping };

  void reply(Output& out, const protocol::Reply& r) const;
  void refuse(Output& out, const protocol::Command& c, std::uint8_t job,
              protocol::ProtocolError code, std::uint8_t field, std::uint16_t index);
  void accept(Output& out, const protocol::Command& c, std::uint8_t job, std::uint8_t info = 0);
  bool id_in_use(std::uint8_t job) const;
  int waiting() const { return static_cast<int>(queue_.size()) + (next_ ? 1 : 0); }
  bool accepts_jobs() const;
  void enqueue(Output& out, protocol::BusJob job, const protocol::Command* commit);
  void plan_next(Output& out);
  void plan_ahead(Output& out);
  void drop_next(Output& out);
  void drop_queue(Output& out);
  void drop_current(Output& out, protocol::Outcome outcome, std::uint32_t elapsed_ms);
  void begin_stop(Output& out, protocol::Outcome outcome);
  void start_motion(Output& out);

  Output on_start(const protocol::Start& c);
  Output on_stop(const protocol::Stop& c);
  Output on_abort(const protocol::Abort& c);
  Output on_reset(const protocol::Reset& c);
  Output on_power(const protocol::Power& c);
  Output on_hold(const protocol::Hold& c);
  Output on_resume(const protocol::Resume& c);
  Output on_override(const protocol::Override& c);
  // Discrete/ContinuousMotion or Held: a job's setpoints are streaming.
  bool in_motion() const;
  State motion_state() const;
  // The percent the current job runs at under override_ (its headroom's clamp).
  std::uint8_t feed_percent(const FeedHeadroom& h) const;
  Output on_home(const protocol::Home& c);
  Output on_jog(const protocol::Jog& c);
  // The JOG refusal of a jog that may not start (else false).
  bool refuse_jog_start(Output& out, const protocol::Jog& c);
  // STOP / ABORT / a fault while jogging: the stop ramp, and how the jog will be reported.
  void stop_jog(Output& out, protocol::Outcome outcome, protocol::JogEnd why);
  // not_homed: the refusal of a job while an axis that must be homed is not (else false).
  bool refuse_unhomed(Output& out, const protocol::Command& c, std::uint8_t job);
  // drives_missing: the refusal of what would move or power the axes while a drive is missing.
  bool refuse_missing(Output& out, const protocol::Command& c, std::uint8_t job);
  void end_homing(Output& out, protocol::Outcome outcome, std::uint32_t elapsed_ms);
  Output on_job_frame(const protocol::Command& c);

  AxisGroupSettings settings_;
  protocol::JobAssembler assembler_;
  State state_ = State::kDisabled;
  bool power_requested_ = false;
  std::optional<protocol::BusJob> current_;
  Phase phase_ = Phase::kPlanning;
  std::uint32_t total_ms_ = 0;
  protocol::Outcome stop_outcome_ = protocol::Outcome::kStopped;
  std::deque<protocol::BusJob> queue_;
  // The buffered job (taken from the queue's front while the current one moves): planning until
  // next_planned_, handed to the runtime once next_started_; its planned time for PROGRESS.
  std::optional<protocol::BusJob> next_;
  bool next_planned_ = false;
  bool next_started_ = false;
  std::uint32_t next_total_ms_ = 0;
  FeedHeadroom current_feed_, next_feed_;
  // Feed override: the commanded percent, the one the moving job runs at (unless held), held.
  std::uint8_t override_ = 100;
  std::uint8_t in_force_ = 100;
  bool held_ = false;
  protocol::ProtocolError last_error_ = protocol::ProtocolError::kOk;
  std::uint8_t last_fault_ = 0;
  std::uint8_t homed_ = 0;
  std::uint8_t missing_ = 0;
  std::uint8_t home_axis_ = protocol::kAllAxes;  // the HOME being served (its axis byte)
  protocol::Outcome homing_outcome_ = protocol::Outcome::kCompleted;  // STOP / ABORT change it
  std::array<double, protocol::kMaxAxes> positions_{};
  // The jog: its axis; whether the group asked for its stop (STOP / ABORT), and how it then ends.
  bool jogging_ = false;
  std::uint8_t jog_axis_ = 0;
  protocol::Jog jog_distance_;  // the JOG_DISTANCE that started the jog (by_distance() if so)
  bool jog_stop_asked_ = false;
  protocol::Outcome jog_outcome_ = protocol::Outcome::kStopped;
  protocol::JogEnd jog_why_ = protocol::JogEnd::kStop;
  // A jog that ended other than by JOG 0: a JOG other than 0 is refused until a JOG 0.
  bool jog_latched_ = false;
  protocol::JogEnd jog_latch_why_ = protocol::JogEnd::kStop;
};

}  // namespace gantry::daemon::motion
