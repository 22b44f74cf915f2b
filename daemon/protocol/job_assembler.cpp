#include "gantry/protocol/job_assembler.hpp"

#include "gantry/protocol/units.hpp"

namespace gantry::daemon::protocol {

namespace {
AssemblyStep refused(const Command& c, std::uint8_t job, ProtocolError code, std::uint8_t field,
                     std::uint16_t index = 0) {
  AssemblyStep s;
  s.reply = Rejection{job, command_byte(c), code, field, index};
  return s;
}
AssemblyStep refused(const Rejection& r) {
  AssemblyStep s;
  s.reply = r;
  return s;
}
}  // namespace

JobAssembler::JobAssembler(AssemblerSettings settings)
    : settings_(std::move(settings)),
      axes_(settings_.machine.axes() >= 1 && settings_.machine.axes() <= kMaxAxes
                ? settings_.machine.axes()
                : kGantryAxes) {}

void JobAssembler::abort() {
  begin_.reset();
  positions_.clear();
  next_ = 0;
  limits_ = {};
  cycle_jerk_ = {};
  checksum_.clear();
  cut_off_.reset();
}

AssemblyStep JobAssembler::two_senders(const Command& c, std::uint8_t job, std::uint16_t index) {
  abort();  // neither sender's job can be trusted: both are told, neither half runs
  return refused(c, job, ProtocolError::kTwoSenders, kWholeFrame, index);
}

AssemblyStep JobAssembler::accept(const Command& c) {
  // An axis the machine does not have, refused as the decoder refuses it (decode_command).
  if (const auto* p = std::get_if<Point>(&c); p && p->axis >= axes_) {
    return refused(c, 0, ProtocolError::kUnknownCommand, 0);
  }
  if (const auto* l = std::get_if<Limit>(&c); l && l->axis >= axes_) {
    return refused(c, l->job, ProtocolError::kOutOfRange, 2, l->axis);
  }
  if (const auto* j = std::get_if<CycleJerk>(&c); j && j->axis >= axes_) {
    return refused(c, j->job, ProtocolError::kOutOfRange, 2, j->axis);
  }
  if (const auto* b = std::get_if<Begin>(&c)) return on_begin(*b);
  if (const auto* p = std::get_if<Point>(&c)) return on_point(*p);
  if (const auto* l = std::get_if<Limit>(&c)) return on_limit(*l);
  if (const auto* j = std::get_if<CycleJerk>(&c)) return on_cycle_jerk(*j);
  if (const auto* m = std::get_if<Commit>(&c)) return on_commit(*m);
  return refused(c, 0, ProtocolError::kUnknownCommand, 0);
}

void JobAssembler::take(const Command& c) { checksum_.add(encode_command(c, 0)); }

std::optional<Rejection> JobAssembler::check_open(const Command& c, std::uint8_t job) const {
  if (!begin_) return Rejection{job, command_byte(c), ProtocolError::kNoJobOpen, 1, 0};
  if (job != begin_->job) {
    return Rejection{job, command_byte(c), ProtocolError::kOtherJobOpen, 1, begin_->job};
  }
  return std::nullopt;
}

AssemblyStep JobAssembler::on_begin(const Begin& b) {
  const Command c{b};
  // A second sender must not be able to destroy the job someone else is typing.
  if (begin_ && begin_->job != b.job) {
    return refused(c, b.job, ProtocolError::kOtherJobOpen, 1, begin_->job);
  }
  // The size is known from BEGIN: a job too big to hold is refused before its frames are sent.
  if (auto v = check_job_caps(b.points, b.repetitions, settings_.machine.caps)) {
    return refused(c, b.job, v->code, v->code == ProtocolError::kTooManyPoints ? 4 : 6, v->index);
  }
  if (b.points < min_via_points(b.method)) {
    return refused(c, b.job, ProtocolError::kTooFewPoints, 4,
                   static_cast<std::uint16_t>(min_via_points(b.method)));
  }
  std::optional<CutOff> cut;
  if (begin_) {  // the open job's id (another id was refused above)
    cut = CutOff{next_, std::nullopt};
    if (next_ == positions_.size()) cut->checksum = checksum_.value();
  }
  abort();  // BEGIN with the open job's id starts it over
  cut_off_ = cut;
  begin_ = b;
  positions_.assign(static_cast<std::size_t>(b.points) * axes_, 0);
  take(c);
  AssemblyStep s;
  s.reply = Accepted{b.job, command_byte(c), 0};
  return s;
}

AssemblyStep JobAssembler::on_point(const Point& p) {
  const Command c{p};
  if (auto r = check_open(c, p.job)) return refused(*r);
  const std::size_t slot = static_cast<std::size_t>(p.index) * axes_ + p.axis;
  if (cut_off_) {
    // A sender that begins again starts with point 0 x: the frame the cut-off sequence expected
    // next, or another value for one already held, comes from someone else.
    if (slot != next_ && cut_off_->next != 0 && slot == cut_off_->next) {
      return two_senders(c, p.job, p.index);
    }
    if (slot < next_ && positions_[slot] != p.position_um) return two_senders(c, p.job, p.index);
  }
  if (p.index >= begin_->points) {
    return refused(c, p.job, ProtocolError::kTooManyPoints, 2, begin_->points);
  }
  const auto expected_point = static_cast<std::uint16_t>(next_ / axes_);
  if (slot < next_)
    return refused(c, p.job, ProtocolError::kDuplicate, p.index == expected_point ? 0 : 2, p.index);
  if (slot > next_) {
    // Name the field that is off: the point index, or (same point) the axis in the command byte.
    return refused(c, p.job, ProtocolError::kPointOutOfOrder, p.index == expected_point ? 0 : 2,
                   expected_point);
  }
  positions_[slot] = p.position_um;
  ++next_;
  // Caught up with where the cut-off sequence stood: from here on both expect the same frames.
  if (cut_off_ && next_ >= cut_off_->next) cut_off_->next = 0;
  take(c);
  return {};
}

AssemblyStep JobAssembler::on_limit(const Limit& l) {
  const Command c{l};
  if (auto r = check_open(c, l.job)) return refused(*r);
  auto& slot = limits_[l.axis][static_cast<int>(l.quantity)];
  if (slot != 0 && cut_off_ && slot != l.value) return two_senders(c, l.job, l.axis);
  if (slot != 0) return refused(c, l.job, ProtocolError::kDuplicate, 3, l.axis);
  slot = l.value;
  take(c);
  return {};
}

AssemblyStep JobAssembler::on_cycle_jerk(const CycleJerk& j) {
  const Command c{j};
  if (auto r = check_open(c, j.job)) return refused(*r);
  if (begin_->repetitions == 1) return refused(c, j.job, ProtocolError::kNotCyclic, 0, j.axis);
  if (cycle_jerk_[j.axis] && cut_off_ && *cycle_jerk_[j.axis] != j.value) {
    return two_senders(c, j.job, j.axis);
  }
  if (cycle_jerk_[j.axis]) return refused(c, j.job, ProtocolError::kDuplicate, 2, j.axis);
  cycle_jerk_[j.axis] = j.value;
  take(c);
  return {};
}

AssemblyStep JobAssembler::on_commit(const Commit& m) {
  const Command c{m};
  if (auto r = check_open(c, m.job)) return refused(*r);
  // The COMMIT of the sequence that was started over carries that sequence's checksum.
  if (cut_off_ && cut_off_->checksum && m.checksum == *cut_off_->checksum &&
      m.checksum != checksum_.value()) {
    return two_senders(c, m.job, 0);
  }
  const auto complete = static_cast<std::uint16_t>(next_ / axes_);
  if (m.points != begin_->points || next_ != positions_.size()) {
    return refused(c, m.job, ProtocolError::kMissingPoints, 2, complete);
  }
  // The daemon's own sum goes back in the index field: it tells a person which sum to look for.
  if (m.checksum != checksum_.value()) {
    return refused(c, m.job, ProtocolError::kBadChecksum, 4, checksum_.value());
  }

  BusJob job;
  job.id = begin_->job;
  job.start_when_planned = (begin_->flags & kFlagStartWhenPlanned) != 0;
  PlanRequest& r = job.request;
  r.method = begin_->method;
  r.repetitions = begin_->repetitions;
  r.options.jerk_ramp = settings_.jerk_ramp;
  r.options.windowing = settings_.windowing;
  r.options.max_windowed_refine_evaluations = settings_.windowed_budget;
  if (r.repetitions <= 1) {
    r.options.suppress_modes = settings_.suppress_modes;
    r.options.residual_tolerance = settings_.residual_tolerance;
  }
  r.via_points.resize(begin_->points, axes_);
  for (int i = 0; i < begin_->points; ++i) {
    for (int a = 0; a < axes_; ++a) {
      r.via_points(i, a) = position_to_mm(positions_[static_cast<std::size_t>(i) * axes_ + a]);
    }
  }
  r.limits = settings_.machine.limits;
  r.limits.axes.resize(axes_);
  for (int a = 0; a < axes_; ++a) {
    AxisLimits& l = r.limits.axes[a];
    double* lo[] = {&l.v_min, &l.a_min, &l.j_min};
    double* hi[] = {&l.v_max, &l.a_max, &l.j_max};
    for (int q = 0; q < 3; ++q) {
      if (limits_[a][q] == 0) continue;  // not given: the machine limit
      *hi[q] = limit_to_si(limits_[a][q]);
      *lo[q] = -*hi[q];
    }
  }
  if (r.repetitions > 1) {
    r.cycle_jerk.assign(axes_, 0.0);
    for (int a = 0; a < axes_; ++a) {
      if (cycle_jerk_[a]) r.cycle_jerk[a] = jerk_to_si(*cycle_jerk_[a]);
    }
  }
  if (auto v = check_job(r, settings_.machine)) {
    return refused(c, m.job, v->code, rejection_field(*v), rejection_index(*v));
  }
  abort();
  AssemblyStep s;
  s.job = std::move(job);
  return s;
}

}  // namespace gantry::daemon::protocol
