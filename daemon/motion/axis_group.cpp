#include "gantry/motion/axis_group.hpp"

#include <algorithm>
#include <cmath>

#include "gantry/motion/feed_rate.hpp"

namespace gantry::daemon::motion {

using namespace protocol;

namespace {
std::uint32_t to_ms(std::int64_t ns) {
  if (ns <= 0) return 0;
  return static_cast<std::uint32_t>(std::min<std::int64_t>(ns / 1000000, 0xFFFFFFFF));
}
}  // namespace

AxisGroup::AxisGroup(AxisGroupSettings settings)
    : settings_(std::move(settings)), assembler_(settings_.assembler) {}

void AxisGroup::reply(Output& out, const Reply& r) const {
  out.frames.push_back(encode_reply(r, settings_.ids.reply()));
}

void AxisGroup::refuse(Output& out, const Command& c, std::uint8_t job, ProtocolError code,
                       std::uint8_t field, std::uint16_t index) {
  last_error_ = code;
  reply(out, Rejection{job, command_byte(c), code, field, index});
}

void AxisGroup::accept(Output& out, const Command& c, std::uint8_t job, std::uint8_t info) {
  reply(out, Accepted{job, command_byte(c), info});
}

bool AxisGroup::id_in_use(std::uint8_t job) const {
  if (current_ && current_->id == job) return true;
  if (next_ && next_->id == job) return true;
  return std::any_of(queue_.begin(), queue_.end(), [&](const BusJob& j) { return j.id == job; });
}

bool AxisGroup::accepts_jobs() const {
  return state_ == State::kStandstill || state_ == State::kPlanning || in_motion();
}

bool AxisGroup::in_motion() const {
  return state_ == State::kDiscreteMotion || state_ == State::kContinuousMotion ||
         state_ == State::kHeld;
}

State AxisGroup::motion_state() const {
  if (held_) return State::kHeld;
  return current_->request.repetitions > 1 ? State::kContinuousMotion : State::kDiscreteMotion;
}

std::uint8_t AxisGroup::feed_percent(const FeedHeadroom& h) const {
  const double rate = start_rate(override_ / 100.0, h.max_percent / 100.0);
  return static_cast<std::uint8_t>(std::lround(rate * 100.0));
}

std::uint8_t AxisGroup::override_in_force() const {
  return current_ && phase_ == Phase::kMoving ? in_force_ : override_;
}

Output AxisGroup::on_frame(const can::Frame& frame, Origin origin) {
  if (frame.id != settings_.ids.command()) return {};
  Decoded d = decode_command(frame, assembler_.axes());
  if (const auto* r = std::get_if<Rejection>(&d)) {
    Output out;
    last_error_ = r->code;
    reply(out, *r);
    return out;
  }
  const Command& c = std::get<Command>(d);
  if (origin == Origin::kBus) {
    if (auto r = check_bus_access(c, settings_.bus_access)) {
      Output out;
      last_error_ = r->code;
      reply(out, *r);
      return out;
    }
  }
  return on_command(c);
}

Output AxisGroup::on_command(const Command& c) {
  if (is_job_frame(c)) return on_job_frame(c);
  if (const auto* s = std::get_if<Start>(&c)) return on_start(*s);
  if (const auto* s = std::get_if<Stop>(&c)) return on_stop(*s);
  if (const auto* a = std::get_if<Abort>(&c)) return on_abort(*a);
  if (const auto* r = std::get_if<Reset>(&c)) return on_reset(*r);
  if (const auto* p = std::get_if<Power>(&c)) return on_power(*p);
  if (const auto* h = std::get_if<Hold>(&c)) return on_hold(*h);
  if (const auto* r = std::get_if<Resume>(&c)) return on_resume(*r);
  if (const auto* o = std::get_if<Override>(&c)) return on_override(*o);
  if (const auto* h = std::get_if<Home>(&c)) return on_home(*h);
  if (const auto* j = std::get_if<Jog>(&c)) return on_jog(*j);
  Output out;
  reply(out, status());  // StatusRequest
  return out;
}

Output AxisGroup::on_job_frame(const Command& c) {
  Output out;
  const std::uint8_t job = job_of(c);
  // ErrorStop refuses every command until a reset, the assembly of a job included.
  if (state_ == State::kErrorStop) {
    refuse(out, c, job, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
    return out;
  }
  if (std::holds_alternative<Begin>(c) && id_in_use(job)) {
    // START and ABORT name jobs by id: two live jobs with one id would be ambiguous.
    refuse(out, c, job, ProtocolError::kDuplicate, 1, job);
    return out;
  }
  if (std::holds_alternative<Commit>(c) && assembler_.open() && assembler_.job() == job) {
    // Checked before the assembler sees COMMIT, so a refused COMMIT keeps the assembled job and
    // the sender can commit it again later.
    if (!accepts_jobs()) {
      refuse(out, c, job, ProtocolError::kWrongState, kWholeFrame,
             static_cast<std::uint16_t>(state_));
      return out;
    }
    if (current_ && waiting() >= settings_.queue_length) {
      refuse(out, c, job, ProtocolError::kQueueFull, kWholeFrame,
             static_cast<std::uint16_t>(settings_.queue_length));
      return out;
    }
    if (refuse_unhomed(out, c, job)) return out;
  }
  AssemblyStep step = assembler_.accept(c);
  if (step.reply) {
    if (const auto* r = std::get_if<Rejection>(&*step.reply)) last_error_ = r->code;
    reply(out, *step.reply);
  }
  if (step.job) enqueue(out, std::move(*step.job), &c);
  return out;
}

Output AxisGroup::submit(BusJob job) {
  Output out;
  const Command commit{
      Commit{job.id, static_cast<std::uint16_t>(job.request.via_points.rows()), 0}};
  if (job.id == 0) {
    refuse(out, commit, job.id, ProtocolError::kBadJobId, 1, 0);
  } else if (id_in_use(job.id)) {
    refuse(out, commit, job.id, ProtocolError::kDuplicate, 1, job.id);
  } else if (!accepts_jobs()) {
    refuse(out, commit, job.id, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
  } else if (current_ && waiting() >= settings_.queue_length) {
    refuse(out, commit, job.id, ProtocolError::kQueueFull, kWholeFrame,
           static_cast<std::uint16_t>(settings_.queue_length));
  } else if (refuse_unhomed(out, commit, job.id)) {
  } else if (auto v = check_job(job.request, settings_.assembler.machine)) {
    refuse(out, commit, job.id, v->code, rejection_field(*v), rejection_index(*v));
  } else {
    enqueue(out, std::move(job), &commit);
  }
  return out;
}

void AxisGroup::enqueue(Output& out, BusJob job, const Command* commit) {
  const auto ahead = static_cast<std::uint8_t>(waiting() + (current_ ? 1 : 0));
  const std::uint8_t id = job.id;
  queue_.push_back(std::move(job));
  accept(out, *commit, id, ahead);
  plan_next(out);
  plan_ahead(out);
}

void AxisGroup::plan_next(Output& out) {
  if (current_ || queue_.empty() || state_ != State::kStandstill) return;
  current_ = std::move(queue_.front());
  queue_.pop_front();
  phase_ = Phase::kPlanning;
  total_ms_ = 0;
  state_ = State::kPlanning;
  out.actions.push_back({ActionKind::kPlan, current_->id});
  out.job = *current_;
}

// PLCopen "buffered": while a job moves, the first queued job (if it starts when planned) is
// planned from where the moving one ends, and started behind it as soon as it is planned, so its
// first setpoint follows the moving job's last one in the next cycle. A job that waits for START
// is planned only once the axes are at rest (START is refused while anything moves).
void AxisGroup::plan_ahead(Output& out) {
  if (!current_ || phase_ != Phase::kMoving || next_ || queue_.empty() ||
      !queue_.front().start_when_planned) {
    return;
  }
  next_ = std::move(queue_.front());
  queue_.pop_front();
  next_planned_ = next_started_ = false;
  next_total_ms_ = 0;
  out.actions.push_back({ActionKind::kPlan, next_->id, current_->id});
  out.job = *next_;
}

// The buffered job goes, with DONE aborted (its plan, or its planning, discarded).
void AxisGroup::drop_next(Output& out) {
  if (!next_) return;
  out.actions.push_back({ActionKind::kDiscardPlan, next_->id});
  reply(out, Done{next_->id, Outcome::kAborted, 0});
  next_.reset();
}

void AxisGroup::drop_queue(Output& out) {
  drop_next(out);
  for (const BusJob& j : queue_) reply(out, Done{j.id, Outcome::kAborted, 0});
  queue_.clear();
}

void AxisGroup::drop_current(Output& out, Outcome outcome, std::uint32_t elapsed_ms) {
  if (!current_) return;
  if (phase_ == Phase::kPlanning || phase_ == Phase::kPlanned) {
    out.actions.push_back({ActionKind::kDiscardPlan, current_->id});
  }
  reply(out, Done{current_->id, outcome, elapsed_ms});
  current_.reset();
  if (state_ == State::kPlanning) state_ = State::kStandstill;
}

void AxisGroup::begin_stop(Output& out, Outcome outcome) {
  // The buffered job was planned from where the moving job ends, which the stop changes: a
  // started one is stopped with it (DONE aborted), one still planning goes back to the queue's
  // front, to be planned again from where the stop ends.
  if (next_ && next_started_) {
    drop_next(out);
  } else if (next_) {
    out.actions.push_back({ActionKind::kDiscardPlan, next_->id});
    queue_.push_front(std::move(*next_));
    next_.reset();
  }
  phase_ = Phase::kStopping;
  held_ = false;  // STOP and ABORT end a held job too
  stop_outcome_ = outcome;
  state_ = State::kStopping;
  out.actions.push_back({ActionKind::kControlledStop, current_->id});
}

void AxisGroup::start_motion(Output& out) {
  phase_ = Phase::kMoving;
  held_ = false;
  in_force_ = feed_percent(current_feed_);
  state_ = motion_state();
  out.actions.push_back({ActionKind::kStartMotion, current_->id});
  plan_ahead(out);
}

Output AxisGroup::on_start(const Start& c) {
  Output out;
  const Command cmd{c};
  const bool is_current = current_ && current_->id == c.job;
  if (state_ == State::kPlanning && is_current) {
    refuse(out, cmd, c.job, ProtocolError::kNotPlanned, 1, c.job);
  } else if (state_ != State::kStandstill) {
    refuse(out, cmd, c.job, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
  } else if (!is_current) {
    const bool queued = id_in_use(c.job);
    refuse(out, cmd, c.job, queued ? ProtocolError::kNotPlanned : ProtocolError::kUnknownJob, 1,
           c.job);
  } else if (!refuse_missing(out, cmd, c.job) && !refuse_unhomed(out, cmd, c.job)) {
    accept(out, cmd, c.job);
    start_motion(out);
  }
  return out;
}

bool AxisGroup::refuse_missing(Output& out, const Command& c, std::uint8_t job) {
  if (missing_ == 0) return false;
  refuse(out, c, job, ProtocolError::kDrivesMissing, kWholeFrame, missing_);
  return true;
}

bool AxisGroup::refuse_unhomed(Output& out, const Command& c, std::uint8_t job) {
  const std::uint8_t missing = settings_.homing_required & static_cast<std::uint8_t>(~homed_);
  if (missing == 0) return false;
  refuse(out, c, job, ProtocolError::kNotHomed, kWholeFrame, missing);
  return true;
}

Output AxisGroup::on_home(const Home& c) {
  Output out;
  const Command cmd{c};
  if (c.axis != kAllAxes && c.axis >= assembler_.axes()) {  // as the decoder refuses it
    refuse(out, cmd, 0, ProtocolError::kOutOfRange, 1, c.axis);
    return out;
  }
  // Only at rest with nothing planned: homing moves the axes and redefines their positions, which
  // a planned job would start from.
  if (state_ != State::kStandstill || current_ || !queue_.empty()) {
    refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
    return out;
  }
  if (refuse_missing(out, cmd, 0)) return out;
  accept(out, cmd, 0);
  home_axis_ = c.axis;
  homing_outcome_ = Outcome::kCompleted;
  state_ = State::kHoming;
  const auto axes =
      static_cast<std::uint8_t>(c.axis == kAllAxes ? (1u << assembler_.axes()) - 1 : 1u << c.axis);
  out.actions.push_back({ActionKind::kHome, 0, 0, 0, axes});
  return out;
}

void AxisGroup::end_homing(Output& out, Outcome outcome, std::uint32_t elapsed_ms) {
  reply(out, Done{0, outcome, elapsed_ms, home_axis_});
}

Output AxisGroup::on_homing_done(std::int64_t elapsed_ns) {
  Output out;
  if (state_ != State::kHoming) return out;  // a failure: on_fault ended it
  end_homing(out, homing_outcome_, to_ms(elapsed_ns));
  state_ = State::kStandstill;
  plan_next(out);
  return out;
}

Output AxisGroup::on_stop(const Stop& c) {
  Output out;
  const Command cmd{c};
  if (state_ == State::kDisabled || state_ == State::kErrorStop) {
    refuse(out, cmd, c.job, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
    return out;
  }
  if (c.job != 0 && !(current_ && current_->id == c.job)) {
    refuse(out, cmd, c.job, ProtocolError::kUnknownJob, 1, c.job);
    return out;
  }
  accept(out, cmd, c.job);
  if (jogging_) {
    if (!jog_stop_asked_) stop_jog(out, Outcome::kStopped, JogEnd::kStop);
    drop_queue(out);
    return out;
  }
  if (state_ == State::kHoming) {
    // The drives stop homing by themselves (bit 4 falls); DONE stopped when every one is over.
    homing_outcome_ = Outcome::kStopped;
    out.actions.push_back({ActionKind::kStopHoming, 0});
    return out;
  }
  // STOP ends everything: the queue goes as well, as MC_Stop aborts every buffered command.
  if (in_motion()) {
    begin_stop(out, Outcome::kStopped);
  } else if (state_ != State::kStopping) {
    drop_current(out, Outcome::kAborted, 0);
  }
  drop_queue(out);
  return out;
}

Output AxisGroup::on_abort(const Abort& c) {
  Output out;
  const Command cmd{c};
  const bool moving = in_motion();
  if (c.job == 0) {
    accept(out, cmd, 0);
    assembler_.abort();
    if (state_ == State::kHoming) {
      homing_outcome_ = Outcome::kAborted;
      out.actions.push_back({ActionKind::kStopHoming, 0});
    }
    if (jogging_ && !jog_stop_asked_) stop_jog(out, Outcome::kAborted, JogEnd::kStop);
    if (current_ && moving) {
      begin_stop(out, Outcome::kAborted);
    } else if (current_ && phase_ != Phase::kStopping) {
      drop_current(out, Outcome::kAborted, 0);
    }
    drop_queue(out);
    return out;
  }
  if (assembler_.open() && assembler_.job() == c.job) {
    accept(out, cmd, c.job);
    assembler_.abort();
    return out;
  }
  if (next_ && next_->id == c.job) {
    accept(out, cmd, c.job);
    if (next_started_) {
      // Already queued behind the moving job: taking it out again without a jump means stopping
      // the motion; both end (the moving job with DONE aborted when the stop is over).
      begin_stop(out, Outcome::kAborted);
    } else {
      drop_next(out);
      plan_ahead(out);
    }
    return out;
  }
  auto it =
      std::find_if(queue_.begin(), queue_.end(), [&](const BusJob& j) { return j.id == c.job; });
  if (it != queue_.end()) {
    accept(out, cmd, c.job);
    reply(out, Done{c.job, Outcome::kAborted, 0});
    queue_.erase(it);
    return out;
  }
  if (current_ && current_->id == c.job) {
    accept(out, cmd, c.job);
    if (moving) {
      begin_stop(out, Outcome::kAborted);
    } else if (phase_ != Phase::kStopping) {
      drop_current(out, Outcome::kAborted, 0);
      plan_next(out);  // only this job was aborted: the queue goes on
    }
    return out;
  }
  refuse(out, cmd, c.job, ProtocolError::kUnknownJob, 1, c.job);
  return out;
}

Output AxisGroup::on_reset(const Reset& c) {
  Output out;
  const Command cmd{c};
  if (state_ == State::kErrorStop) {
    accept(out, cmd, 0);
    assembler_.abort();
    last_error_ = ProtocolError::kOk;
    last_fault_ = 0;
    out.actions.push_back({ActionKind::kResetFaults, 0});
    // Reset leads to Disabled; with power requested the drives are enabled again and
    // on_drives_enabled brings the group to Standstill. Not with a drive missing: power would
    // come on later, by itself, when it returns; POWER again once it is there.
    if (missing_ != 0) power_requested_ = false;
    if (power_requested_) out.actions.push_back({ActionKind::kEnableDrives, 0});
    state_ = State::kDisabled;
  } else if (state_ == State::kDisabled || (state_ == State::kStandstill && !current_)) {
    accept(out, cmd, 0);
    assembler_.abort();
    last_error_ = ProtocolError::kOk;
    // Drives lost to a bus-off or a reboot whose restart did not complete are restarted here too
    // (the runtime resets only drives that are lost or in fault).
    out.actions.push_back({ActionKind::kResetFaults, 0});
  } else {
    refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
  }
  return out;
}

Output AxisGroup::on_power(const Power& c) {
  Output out;
  const Command cmd{c};
  if (c.on) {
    if (state_ == State::kErrorStop) {
      refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
             static_cast<std::uint16_t>(state_));
      return out;
    }
    if (state_ == State::kDisabled && refuse_missing(out, cmd, 0)) return out;
    accept(out, cmd, 0);
    if (state_ == State::kDisabled && !power_requested_) {
      power_requested_ = true;
      out.actions.push_back({ActionKind::kEnableDrives, 0});
    }
    return out;
  }
  if (in_motion() || state_ == State::kStopping || state_ == State::kHoming ||
      state_ == State::kJogging) {
    // Cutting power while moving would let the axes coast: stop first.
    refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
           static_cast<std::uint16_t>(state_));
    return out;
  }
  accept(out, cmd, 0);
  drop_current(out, Outcome::kAborted, 0);
  drop_queue(out);
  if (power_requested_ || state_ != State::kDisabled) {
    out.actions.push_back({ActionKind::kDisableDrives, 0});
  }
  power_requested_ = false;
  if (state_ != State::kErrorStop) state_ = State::kDisabled;
  return out;
}

Output AxisGroup::on_drives_enabled() {
  Output out;
  if (state_ == State::kDisabled && power_requested_) {
    state_ = State::kStandstill;
    plan_next(out);
  }
  return out;
}

Output AxisGroup::on_plan_done(std::uint8_t job, const PlanOutcome& o, const FeedHeadroom& feed) {
  Output out;
  const double ms = std::ceil(std::max(0.0, o.total_time_s) * 1000.0);
  PlanResult r{job, o.result, o.budget_exhausted,
               static_cast<std::uint32_t>(std::min(ms, 4294967295.0))};
  if (o.result != ProtocolError::kOk) r.total_time_ms = 0;
  if (next_ && next_->id == job && !next_planned_) {
    // The buffered job: started behind the moving one at once, or refused and the next in the
    // queue tried.
    reply(out, r);
    if (o.result != ProtocolError::kOk) {
      last_error_ = o.result;
      next_.reset();
      plan_ahead(out);
      return out;
    }
    next_planned_ = next_started_ = true;
    next_total_ms_ = r.total_time_ms;
    next_feed_ = feed;
    out.actions.push_back({ActionKind::kStartMotion, job});
    return out;
  }
  if (!current_ || current_->id != job || phase_ != Phase::kPlanning) return out;  // stale
  reply(out, r);
  state_ = State::kStandstill;
  if (o.result != ProtocolError::kOk) {
    last_error_ = o.result;
    current_.reset();
    plan_next(out);
    return out;
  }
  phase_ = Phase::kPlanned;
  total_ms_ = r.total_time_ms;
  current_feed_ = feed;
  if (current_->start_when_planned) start_motion(out);
  return out;
}

Output AxisGroup::on_motion_done(std::uint8_t job, std::int64_t elapsed_ns) {
  Output out;
  if (!current_ || current_->id != job || phase_ != Phase::kMoving) return out;
  reply(out, Done{job, Outcome::kCompleted, to_ms(elapsed_ns)});
  current_.reset();
  state_ = State::kStandstill;
  if (next_) {
    // The buffered job takes over: moving already (its first setpoint follows in the next
    // cycle), or still planning (then the axes stand still until it is planned).
    current_ = std::move(next_);
    next_.reset();
    if (next_started_) {
      // It started behind the other one under the same feed: held still if that one was held.
      phase_ = Phase::kMoving;
      total_ms_ = next_total_ms_;
      current_feed_ = next_feed_;
      in_force_ = feed_percent(current_feed_);
      state_ = motion_state();
      plan_ahead(out);
    } else {
      phase_ = Phase::kPlanning;
      total_ms_ = 0;
      held_ = false;
      state_ = State::kPlanning;
    }
    return out;
  }
  held_ = false;
  plan_next(out);
  return out;
}

Output AxisGroup::on_stop_done(std::int64_t elapsed_ns) {
  Output out;
  if (state_ != State::kStopping || !current_) return out;
  reply(out, Done{current_->id, stop_outcome_, to_ms(elapsed_ns)});
  current_.reset();
  state_ = State::kStandstill;
  plan_next(out);
  return out;
}

Output AxisGroup::on_fault(FaultCode code, std::uint8_t axis, std::uint32_t detail,
                           std::int64_t elapsed_ns) {
  Output out;
  reply(out, Fault{current_job(), code, axis, detail});
  last_fault_ = static_cast<std::uint8_t>(code);
  if (state_ == State::kHoming) {
    // The other drives stop homing too; the HOME is over, faulted.
    out.actions.push_back({ActionKind::kStopHoming, 0});
    end_homing(out, Outcome::kFaulted, to_ms(elapsed_ns));
  }
  if (jogging_) {
    // The jogging axis, if its drive still follows, comes to rest on the jog's stop ramp.
    if (!jog_stop_asked_) out.actions.push_back({ActionKind::kJogStop, 0});
    reply(out, Done{0, Outcome::kFaulted, 0, jog_end_byte(jog_axis_, JogEnd::kFault)});
    jogging_ = false;
    jog_latched_ = true;
    jog_latch_why_ = JogEnd::kFault;
  }
  if (current_) {
    if (phase_ == Phase::kMoving || phase_ == Phase::kStopping) {
      // Bring the axes that still follow to rest; the faulty drive runs its own fault reaction.
      out.actions.push_back({ActionKind::kControlledStop, current_->id});
      reply(out, Done{current_->id, Outcome::kFaulted, to_ms(elapsed_ns)});
      current_.reset();
    } else {
      drop_current(out, Outcome::kAborted, 0);
    }
  }
  drop_queue(out);
  assembler_.abort();
  held_ = false;
  state_ = State::kErrorStop;
  return out;
}

std::optional<can::Frame> AxisGroup::progress(std::int64_t elapsed_ns,
                                              std::int64_t trajectory_ns) const {
  if (jogging_) {
    // A jog has no planned end: percent 0, the time since it started.
    return encode_reply(Progress{0, state_, 0, to_ms(elapsed_ns)}, settings_.ids.reply());
  }
  if (!current_ || phase_ != Phase::kMoving) return std::nullopt;
  const std::uint32_t ms = to_ms(elapsed_ns);
  if (trajectory_ns < 0) trajectory_ns = elapsed_ns;
  const std::uint32_t percent =
      total_ms_ == 0 ? 100u
                     : static_cast<std::uint32_t>(std::min<std::uint64_t>(
                           100, std::uint64_t{to_ms(trajectory_ns)} * 100 / total_ms_));
  return encode_reply(Progress{current_->id, state_, static_cast<std::uint8_t>(percent), ms},
                      settings_.ids.reply());
}

StatusReply AxisGroup::status() const {
  if (state_ == State::kDisabled && missing_ != 0) {
    // Nothing can be queued while Disabled: byte 3 names the drives waited for.
    return StatusReply{current_job(), State::kWaitingForDrives, missing_, last_error_,
                       last_fault_,   override_in_force(),      homed_};
  }
  return StatusReply{current_job(), state_,      static_cast<std::uint8_t>(waiting()),
                     last_error_,   last_fault_, override_in_force(),
                     homed_};
}

}  // namespace gantry::daemon::motion

namespace gantry::daemon::motion {

Output AxisGroup::on_hold(const Hold& c) {
  Output out;
  const Command cmd{c};
  if (!in_motion() || !current_) {
    refuse(out, cmd, c.job, ProtocolError::kNotMoving, kWholeFrame,
           static_cast<std::uint16_t>(state_));
  } else if (c.job != 0 && c.job != current_->id) {
    refuse(out, cmd, c.job, ProtocolError::kUnknownJob, 1, c.job);
  } else if (held_) {
    accept(out, cmd, current_->id);  // held already: nothing changes
  } else {
    // Also at 100 % on a plan that uses a machine limit to the full: the planner thread starts
    // the ramp where the path ahead leaves headroom, or the job comes to rest at its own end
    // (motion/local_headroom.hpp). No moving job is refused a hold.
    accept(out, cmd, current_->id);
    held_ = true;
    state_ = State::kHeld;
    out.actions.push_back({ActionKind::kHold, current_->id});
  }
  return out;
}

Output AxisGroup::on_resume(const Resume& c) {
  Output out;
  const Command cmd{c};
  if (state_ != State::kHeld || !current_) {
    refuse(out, cmd, c.job, ProtocolError::kNotHeld, kWholeFrame,
           static_cast<std::uint16_t>(state_));
  } else if (c.job != 0 && c.job != current_->id) {
    refuse(out, cmd, c.job, ProtocolError::kNotHeld, 1, c.job);
  } else {
    accept(out, cmd, current_->id, in_force_);
    held_ = false;
    state_ = motion_state();
    out.actions.push_back({ActionKind::kResume, current_->id});
  }
  return out;
}

Output AxisGroup::on_override(const Override& c) {
  Output out;
  override_ = c.percent;
  // A job running at 100 % without headroom keeps it; any other takes the new percent, clamped.
  if (current_ && phase_ == Phase::kMoving && in_force_ <= current_feed_.max_percent) {
    in_force_ = std::min(c.percent, current_feed_.max_percent);
  }
  accept(out, Command{c}, current_job(), override_in_force());
  out.actions.push_back({ActionKind::kOverride, current_job(), 0, c.percent});
  return out;
}

}  // namespace gantry::daemon::motion

namespace gantry::daemon::motion {

bool AxisGroup::refuse_jog_start(Output& out, const Jog& c) {
  const Command cmd{c};
  const auto state = static_cast<std::uint16_t>(state_);
  // Only at rest with nothing planned or queued: a job planned from where the axes stand would
  // start elsewhere after the jog.
  if (state_ != State::kStandstill || current_ || !queue_.empty()) {
    refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame, state);
    return true;
  }
  const auto bit = static_cast<std::uint8_t>(1u << c.axis);
  if (settings_.homing_required & bit & static_cast<std::uint8_t>(~homed_)) {
    // Its soft limits mean nothing until the axis is referenced.
    refuse(out, cmd, 0, ProtocolError::kNotHomed, kWholeFrame, bit);
    return true;
  }
  const protocol::MachineEnvelope& m = settings_.assembler.machine;
  if (c.axis < m.axes() && c.axis < static_cast<int>(m.limits.axes.size())) {
    const double p = positions_[c.axis];
    const double lo = m.workspace_min[c.axis], hi = m.workspace_max[c.axis];
    // 1 um: a jog stopped by the limit stands within a cycle's travel of it, not on it.
    constexpr double kAtLimit = 1e-3;
    const bool outwards = !c.by_distance() && ((c.velocity > 0 && p >= hi - kAtLimit) ||
                                               (c.velocity < 0 && p <= lo + kAtLimit));
    if (p < lo || p > hi || outwards) {
      refuse(out, cmd, 0, ProtocolError::kOutsideSoftLimits, 1, c.axis);
      return true;
    }
    // A jog by distance is refused, not shortened, when its end would leave them.
    const double end = p + c.distance_um * 1e-3;
    if (c.by_distance() && (end < lo || end > hi)) {
      refuse(out, cmd, 0, ProtocolError::kOutsideSoftLimits, 2, c.axis);
      return true;
    }
  }
  return false;
}

Output AxisGroup::on_jog(const Jog& c) {
  Output out;
  const Command cmd{c};
  const protocol::MachineEnvelope& m = settings_.assembler.machine;
  if (c.axis < static_cast<int>(m.limits.axes.size())) {
    const AxisLimits& l = m.limits.axes[c.axis];
    const double v = c.velocity * 0.01;
    if (v > l.v_max || v < l.v_min) {
      refuse(out, cmd, 0, ProtocolError::kAboveMachineLimit, c.by_distance() ? 6 : 3, c.axis);
      return out;
    }
  }
  if (jogging_) {
    if (state_ != State::kJogging) {  // on the stop ramp of a STOP / ABORT
      refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
             static_cast<std::uint16_t>(state_));
    } else if (c.axis != jog_axis_) {
      // One axis at a time.
      refuse(out, cmd, 0, ProtocolError::kWrongState, 1, static_cast<std::uint16_t>(state_));
    } else if (jog_distance_.by_distance() && c.velocity == 0) {
      // JOG 0 lets go of a jog by distance: its stop ramp, short of the target, not latched.
      accept(out, cmd, 0);
      stop_jog(out, Outcome::kStopped, JogEnd::kAtRest);
    } else if (jog_distance_.by_distance() != c.by_distance() ||
               (c.by_distance() && !(c == jog_distance_))) {
      // A jog by distance takes only its own frame again (the refresh) or JOG 0; a jog by
      // velocity takes no JOG_DISTANCE.
      refuse(out, cmd, 0, ProtocolError::kWrongState, kWholeFrame,
             static_cast<std::uint16_t>(state_));
    } else {
      accept(out, cmd, 0);
      out.actions.push_back({ActionKind::kJog, 0, 0, 0, 0, c.axis, c.velocity});
    }
    return out;
  }
  if (c.velocity == 0) {
    // At rest already: nothing to ramp down; it releases a jog that was stopped.
    jog_latched_ = false;
    accept(out, cmd, 0);
    return out;
  }
  if (jog_latched_) {
    // A stopped jog is not started again by a JOG that was on its way when it stopped: like a
    // jog button, it must be let go (JOG 0) first.
    refuse(out, cmd, 0, ProtocolError::kJogNotReleased, kWholeFrame,
           static_cast<std::uint16_t>(jog_latch_why_));
    return out;
  }
  if (refuse_jog_start(out, c)) return out;
  accept(out, cmd, 0);
  jogging_ = true;
  jog_axis_ = c.axis;
  jog_distance_ = c;
  jog_stop_asked_ = false;
  state_ = State::kJogging;
  out.actions.push_back({ActionKind::kJogStart, 0, 0, 0, 0, c.axis, c.velocity, c.distance_um});
  return out;
}

void AxisGroup::stop_jog(Output& out, Outcome outcome, JogEnd why) {
  jog_stop_asked_ = true;
  jog_outcome_ = outcome;
  jog_why_ = why;
  state_ = State::kStopping;
  out.actions.push_back({ActionKind::kJogStop, 0});
}

Output AxisGroup::on_jog_done(JogEnd why, std::int64_t elapsed_ns) {
  Output out;
  if (!jogging_) return out;  // a fault ended it already
  Outcome outcome = why == JogEnd::kAtRest || why == JogEnd::kDistanceReached ? Outcome::kCompleted
                                                                              : Outcome::kStopped;
  // A jog by distance that reached its target before the stop asked for came to the loop says
  // so: it is where it was sent.
  if (jog_stop_asked_ && why != JogEnd::kDistanceReached) {
    outcome = jog_outcome_;
    why = jog_why_;
  }
  reply(out, Done{0, outcome, to_ms(elapsed_ns), jog_end_byte(jog_axis_, why)});
  // Latched as well when a jog by distance reached its target: a refresh still on its way
  // would start the same move again from there.
  if (why != JogEnd::kAtRest) {
    jog_latched_ = true;
    jog_latch_why_ = why;
  }
  jogging_ = false;
  jog_stop_asked_ = false;
  state_ = State::kStandstill;
  plan_next(out);
  return out;
}

}  // namespace gantry::daemon::motion
