#include "gantry/runtime/streamer.hpp"

#include <pthread.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <new>
#include <span>

#include "gantry/cycle_walk.hpp"
#include "gantry/extrema.hpp"
#include "gantry/metrics.hpp"
#include "gantry/motion/local_headroom.hpp"
#include "gantry/sampling.hpp"

namespace gantry::runtime {

namespace {

// `first`, then `second`: segments are stored in normalised time, so they are only copied.
Trajectory followed_by(const Trajectory& first, const Trajectory& second) {
  std::vector<double> durations(first.durations().begin(), first.durations().end());
  durations.insert(durations.end(), second.durations().begin(), second.durations().end());
  std::vector<int> degrees;
  for (int k = 0; k < first.segments(); ++k) degrees.push_back(first.degree(k));
  for (int k = 0; k < second.segments(); ++k) degrees.push_back(second.degree(k));
  Trajectory t;
  t.reset(first.axes(), durations, degrees);
  for (int k = 0; k < t.segments(); ++k) {
    const bool in_first = k < first.segments();
    const Trajectory& from = in_first ? first : second;
    const int j = in_first ? k : k - first.segments();
    for (int a = 0; a < t.axes(); ++a) {
      std::copy(from.coefficients(j, a), from.coefficients(j, a) + poly::kCoefficients,
                t.coefficients(k, a));
    }
  }
  return t;
}

// The duration of a plan, laid out, timing only or kept as its kinds of cycle.
double plan_duration(const Plan& plan) {
  if (plan.compact_cycles()) return cycles_duration(plan);
  return plan.laid_out() ? plan.trajectory.duration() : plan.metrics.duration;
}

// Windows [first, last] of a timing-only plan laid out as one trajectory, time 0 at the start of
// window `first` (for records: all of them; for a hold's search: the ones ahead).
Trajectory lay_out_windows(const Plan& plan, int first, int last, Interpolator& solver) {
  std::vector<int> degrees;
  std::vector<double> coefficients;
  Trajectory window;
  int axes = static_cast<int>(plan.via_points.cols());
  for (int w = first; w <= last; ++w) {
    if (!build_window(plan, w, solver, window)) return {};
    for (int k = 0; k < window.segments(); ++k) {
      degrees.push_back(window.degree(k));
      for (int a = 0; a < axes; ++a) {
        coefficients.insert(coefficients.end(), window.coefficients(k, a),
                            window.coefficients(k, a) + poly::kCoefficients);
      }
    }
  }
  const std::size_t from =
      first == 0 ? 0 : static_cast<std::size_t>(plan.window_first_segment[first]);
  const std::span<const double> durations(plan.durations.data() + from, degrees.size());
  Trajectory t;
  t.reset(axes, durations, degrees);
  std::copy(coefficients.begin(), coefficients.end(), t.coefficients(0, 0));
  return t;
}

// A timing-only or compact cyclic plan laid out in full (for records only).
Trajectory lay_out_whole(const Plan& plan, Interpolator& solver) {
  if (plan.laid_out()) return plan.trajectory;
  if (plan.compact_cycles()) return lay_out_cycles(plan, 0, plan.cycles - 1);
  return lay_out_windows(plan, 0, plan.windows - 1, solver);
}

}  // namespace

double Streamer::plan_start(const Plan& plan, int axis) {
  if (plan.compact_cycles()) return plan.cycle_kinds.front().state(axis, 0.0).p;
  return plan.laid_out() ? plan.trajectory.state(axis, 0.0).p : plan.via_points(0, axis);
}

double Streamer::plan_end(const Plan& plan, int axis) {
  if (plan.compact_cycles()) {
    const Trajectory& last = plan.cycle_kinds.back();
    return last.state(axis, last.duration()).p;
  }
  return plan.laid_out() ? plan.trajectory.state(axis, plan.trajectory.duration()).p
                         : plan.via_points(plan.via_points.rows() - 1, axis);
}

Status Streamer::workspace_violation(const Plan& plan) {
  const int axes = std::min<int>(static_cast<int>(plan.via_points.cols()),
                                 static_cast<int>(config_.workspace_min.size()));
  // The lowest and highest point of every axis, and when: over every window, one at a time.
  std::vector<ValueRange> range(axes);
  Trajectory window;
  double start = 0.0;
  // A compact cyclic plan: every kind once, at the first cycle that runs it.
  const int pieces =
      plan.compact_cycles() ? static_cast<int>(plan.cycle_kinds.size()) : plan.windows;
  for (int w = 0; w < pieces; ++w) {
    if (plan.compact_cycles()) {
      const int cycle = w == 0 ? 0 : w + 1 == pieces ? plan.cycles - 1 : 1;
      start = cycle_start(plan, cycle);
      window = plan.cycle_kinds[w];
    } else if (Status st = build_window(plan, w, solver_, window); !st) {
      // A window that cannot be built was built at plan time: reported as the plan's
      // infeasibility.
      return {ErrorCode::kInfeasible, st.message()};
    }
    for (int a = 0; a < axes; ++a) {
      ValueRange r = trajectory_range(window, a, Derivative::kPosition);
      if (w == 0 || r.min < range[a].min) {
        range[a].min = r.min;
        range[a].min_time = start + r.min_time;
      }
      if (w == 0 || r.max > range[a].max) {
        range[a].max = r.max;
        range[a].max_time = start + r.max_time;
      }
    }
    if (!plan.compact_cycles()) start += window.duration();
  }
  return outside_workspace(range);
}

Status Streamer::outside_workspace(const std::vector<ValueRange>& range) const {
  for (int a = 0; a < static_cast<int>(range.size()); ++a) {
    const ValueRange& r = range[a];
    const double lo = config_.workspace_min[a], hi = config_.workspace_max[a];
    if (r.min < lo - 1e-9 || r.max > hi + 1e-9) {
      const bool low = r.min < lo - 1e-9;
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "the planned path leaves the workspace on axis %s: %.3f mm at t = %.3f s, "
                    "soft limit %.3f mm (the via points are inside; the path overshoots between "
                    "them: add a via point or move the job away from the limit)",
                    axis_name(a).c_str(), low ? r.min : r.max, low ? r.min_time : r.max_time,
                    low ? lo : hi);
      return {ErrorCode::kOutsideWorkspace, buf};
    }
  }
  return Status::ok();
}

Streamer::Streamer(const StreamerConfig& config, SetpointRing& ring, RtShared& shared,
                   StopPlanner stop_planner)
    : config_(config), ring_(ring), shared_(shared), stop_planner_(std::move(stop_planner)) {}

Streamer::~Streamer() { stop(); }

void Streamer::start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable()) return;
  quit_ = false;
  thread_ = std::thread([this] {
    // Threads are named after the classes that run them (docs/architecture.md, "The threads").
    pthread_setname_np(pthread_self(), "streamer");
    run();
  });
}

void Streamer::stop() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Streamer::post_plan(std::uint32_t id, PlanRequest request, std::uint32_t after) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back({Op::kPlan, id, std::move(request), 0, after});
  }
  wake_.notify_all();
}
void Streamer::post_start(std::uint32_t id) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back({Op::kStart, id, {}, 0});
  }
  wake_.notify_all();
}
void Streamer::post(Work w) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back(std::move(w));
  }
  wake_.notify_all();
}
void Streamer::post_override(double rate) { post({Op::kOverride, 0, {}, 0, 0, rate}); }
void Streamer::post_hold() { post({Op::kHold, 0, {}, 0}); }
void Streamer::post_resume() { post({Op::kResume, 0, {}, 0}); }

void Streamer::post_stop() {
  {
    std::lock_guard lock(mutex_);
    // A stop overtakes queued starts: nothing queued behind it should begin moving.
    std::erase_if(work_, [](const Work& w) { return w.op == Op::kStart; });
    work_.push_front({Op::kStop, 0, {}, 0});
  }
  wake_.notify_all();
}
void Streamer::post_forget(std::uint32_t id) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back({Op::kForget, id, {}, 0});
  }
  wake_.notify_all();
}
void Streamer::post_stall(int ms) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back({Op::kStall, 0, {}, ms});
  }
  wake_.notify_all();
}

std::optional<StreamerEvent> Streamer::poll_event() {
  std::lock_guard lock(mutex_);
  if (events_.empty()) return std::nullopt;
  StreamerEvent e = std::move(events_.front());
  events_.pop_front();
  return e;
}

bool Streamer::streaming() const {
  std::lock_guard lock(mutex_);
  return streaming_;
}

bool Streamer::has_plan(std::uint32_t id) const {
  std::lock_guard lock(mutex_);
  return plans_.count(id) != 0;
}

std::optional<Plan> Streamer::plan_of(std::uint32_t id) const {
  std::lock_guard lock(mutex_);
  const auto it = plans_.find(id);
  if (it == plans_.end()) return std::nullopt;
  return it->second;
}

std::optional<Trajectory> Streamer::last_started() const {
  std::lock_guard lock(mutex_);
  if (!last_started_) return std::nullopt;
  return *last_started_;
}

void Streamer::emit(StreamerEvent e) {
  {
    std::lock_guard lock(mutex_);
    events_.push_back(std::move(e));
  }
  if (event_hook_) event_hook_();
}

void Streamer::warm_up() {
  const int axes = static_cast<int>(config_.warm_up_limits.axes.size());
  if (axes == 0) return;
  // An 8-point 5455 job (7 segments: kAuto plans it globally and windowed, so the search,
  // SLSQP, the band solver, the windowed problem and the exact extrema all run once), a 4-point
  // one and a 2-point move (the point-to-point construction), with the machine limits; none is
  // kept. A job posted meanwhile waits for them (a few milliseconds, once).
  PlanRequest r;
  r.method = Method::k5455;
  r.limits = config_.warm_up_limits;
  for (const int points : {8, 4, 2}) {
    r.via_points.setZero(points, axes);
    for (int i = 1; i < points; ++i) {
      for (int a = 0; a < axes; ++a) r.via_points(i, a) = 10.0 * i + 5.0 * a * (i % 2);
    }
    (void)plan_time_optimal(r);
  }
}

void Streamer::run() {
  warm_up();
  const auto tick = std::chrono::duration<double>(config_.period_s * 0.5);
  for (;;) {
    std::optional<Work> w;
    {
      std::unique_lock lock(mutex_);
      if (!stream_ && work_.empty() && !quit_) {
        wake_.wait(lock, [&] { return quit_ || !work_.empty(); });
      }
      if (quit_) return;
      if (!work_.empty()) {
        w = std::move(work_.front());
        work_.pop_front();
      }
    }
    if (w) handle(*w);
    if (stream_) {
      fill_ring();
      if (stream_ && ring_.queued() >= config_.lead) {
        std::unique_lock lock(mutex_);
        wake_.wait_for(lock, tick, [&] { return quit_ || !work_.empty(); });
      }
    }
  }
}

void Streamer::handle(Work& w) {
  switch (w.op) {
    case Op::kPlan:
      // The planner's boundary: a job that does not fit in memory is refused, never an abort.
      // The caps at COMMIT keep accepted jobs far below that; what is left is a machine short of
      // memory. What the failed allocation asked for is free again, so the event can be sent.
      try {
        plan(w.job_id, w.request, w.after);
      } catch (const std::bad_alloc&) {
        StreamerEvent ev;
        ev.kind = StreamerEventKind::kPlanFailed;
        ev.job_id = w.job_id;
        ev.code = ErrorCode::kBadInput;
        ev.message = "out of memory while planning " + std::to_string(w.request.via_points.rows()) +
                     " via points x " + std::to_string(w.request.repetitions) + " repetitions";
        emit(std::move(ev));
      }
      break;
    case Op::kStart:
      try {
        start_job(w.job_id);
      } catch (const std::bad_alloc&) {
        StreamerEvent ev;
        ev.kind = StreamerEventKind::kStartRefused;
        ev.job_id = w.job_id;
        ev.code = ErrorCode::kBadInput;
        ev.message = "out of memory while starting the job";
        emit(std::move(ev));
      }
      break;
    case Op::kStop:
      stop_now();
      break;
    case Op::kForget: {
      if (pending_ && pending_->job_id == w.job_id) pending_.reset();
      std::lock_guard lock(mutex_);
      plans_.erase(w.job_id);
      envelopes_.erase(w.job_id);
      break;
    }
    case Op::kOverride:
      override_rate_ = std::clamp(w.rate, 0.0, daemon::motion::kMaxOverride);
      if (!held_) apply_feed("override");
      break;
    case Op::kHold:
      // Too late when the job's last setpoint is queued already (it ends on its own; a job
      // buffered behind it, streaming by now, is the one held).
      if (!stream_ || stream_->stop_ramp) break;
      held_ = true;
      apply_feed("hold", true);
      break;
    case Op::kResume:
      held_ = false;
      apply_feed("resume", true);
      break;
    case Op::kStall:
      std::this_thread::sleep_for(std::chrono::milliseconds(w.ms));
      break;
  }
}

CommandedState::Snapshot Streamer::where_queued_motion_ends(std::uint32_t after) const {
  CommandedState::Snapshot here = shared_.commanded.read();
  const Stream* s = pending_ ? &*pending_ : stream_ ? &*stream_ : nullptr;
  if (s && !s->stop_ramp && (after == 0 || s->job_id == after)) {
    for (int a = 0; a < kMaxAxes && a < config_.axes; ++a) {
      here.position[a] =
          s->timing ? plan_end(*s->timing, a) : s->trajectory.state(a, s->trajectory.duration()).p;
      here.velocity[a] = here.acceleration[a] = 0.0;
    }
    return here;
  }
  // Fully queued: its end is the last setpoint queued, until the loop has sent it.
  const bool pending = ring_.queued() > 0 || shared_.moving.load(std::memory_order_acquire);
  if (!s && last_end_ && pending && (after == 0 || last_end_->job_id == after)) {
    for (int a = 0; a < kMaxAxes; ++a) {
      here.position[a] = last_end_->position[a];
      here.velocity[a] = here.acceleration[a] = 0.0;
    }
  }
  return here;
}

void Streamer::plan(std::uint32_t id, PlanRequest& req, std::uint32_t after) {
  StreamerEvent ev;
  ev.job_id = id;
  // A job starts where the axes are: a first via point away from the commanded position gets the
  // commanded position put in front of it, so the move begins from rest where the gantry stands
  // instead of jumping there.
  // A cyclic job cannot have it: its cycle would no longer end where it starts. It gets an
  // approach of its own instead, from rest here to rest on its first via point, and the cycles
  // follow it as planned (both ends at rest with zero jerk: the joint is jerk-continuous).
  // A buffered job starts where the job ahead of it ends.
  const auto here = after != 0 ? where_queued_motion_ends(after) : shared_.commanded.read();
  const int axes = static_cast<int>(req.via_points.cols());
  std::optional<Trajectory> approach;
  if (axes > 0 && axes <= kMaxAxes && req.via_points.rows() > 0) {
    double dist = 0.0;
    for (int a = 0; a < axes; ++a)
      dist = std::max(dist, std::fabs(req.via_points(0, a) - here.position[a]));
    if (dist > config_.start_tolerance_mm && req.repetitions > 1) {
      PlanRequest to_start;
      to_start.method = req.method;
      to_start.limits = req.limits;
      to_start.options = req.options;
      to_start.via_points.resize(2, axes);
      for (int a = 0; a < axes; ++a) to_start.via_points(0, a) = here.position[a];
      to_start.via_points.row(1) = req.via_points.row(0);
      auto planned = plan_time_optimal(to_start);
      if (!planned) {
        ev.kind = StreamerEventKind::kPlanFailed;
        ev.code = planned.error().code;
        ev.message =
            "the approach from the current position to the cyclic job's first via point: " +
            planned.error().message;
        emit(std::move(ev));
        return;
      }
      approach = std::move(planned).value().trajectory;
      ev.approach_s = approach->duration();
    } else if (dist > config_.start_tolerance_mm) {
      Eigen::MatrixXd p(req.via_points.rows() + 1, axes);
      for (int a = 0; a < axes; ++a) p(0, a) = here.position[a];
      p.bottomRows(req.via_points.rows()) = req.via_points;
      req.via_points = p;
      ev.prepended_start = true;
    } else {
      for (int a = 0; a < axes; ++a) req.via_points(0, a) = here.position[a];
    }
  }
  // Streamed window by window, a windowed plan needs only its timing (issue 12).
  if (config_.stream_windows) req.options.lay_out = false;
  const auto t0 = std::chrono::steady_clock::now();
  auto result = plan_time_optimal(req);
  ev.planning_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!result) {
    ev.kind = StreamerEventKind::kPlanFailed;
    ev.code = result.error().code;
    ev.message = result.error().message;
    emit(std::move(ev));
    return;
  }
  if (approach && result.value().compact_cycles()) {
    // The approach runs once, in front of the first cycle: it becomes part of the first kind.
    Plan& p = result.value();
    p.cycle_kinds.front() = followed_by(*approach, p.cycle_kinds.front());
    p.metrics = merge_metrics(compute_metrics(*approach), p.metrics);
    p.metrics.duration = cycles_duration(p);
  } else if (approach) {
    result.value().trajectory = followed_by(*approach, result.value().trajectory);
  }
  // The whole path, not only the via points, must stay inside the workspace.
  Status inside;
  if (!result.value().laid_out()) {
    inside = workspace_violation(result.value());
  } else {
    const Trajectory& traj = result.value().trajectory;
    std::vector<ValueRange> range;
    for (int a = 0; a < traj.axes() && a < static_cast<int>(config_.workspace_min.size()); ++a) {
      range.push_back(trajectory_range(traj, a, Derivative::kPosition));
    }
    inside = outside_workspace(range);
  }
  if (!inside) {
    ev.kind = StreamerEventKind::kPlanFailed;
    ev.code = inside.code();
    ev.message = inside.message();
    emit(std::move(ev));
    return;
  }
  ev.kind = StreamerEventKind::kPlanned;
  ev.total_time = plan_duration(result.value());
  ev.virtual_points = result.value().virtual_points;
  ev.evaluations = result.value().evaluations;
  ev.windowed_budget = req.options.max_windowed_refine_evaluations;
  ev.budget_exhausted = result.value().budget_exhausted;
  ev.feed = envelope_of(result.value());
  ev.residuals = result.value().residuals;
  ev.time_optimal_s = result.value().time_optimal_duration;
  {
    std::lock_guard lock(mutex_);
    plans_[id] = std::move(result).value();
    envelopes_[id] = ev.feed;
  }
  emit(std::move(ev));
}

void Streamer::start_job(std::uint32_t id) {
  StreamerEvent ev;
  ev.job_id = id;
  ev.kind = StreamerEventKind::kStartRefused;
  std::optional<Plan> plan;
  daemon::motion::FeedEnvelope envelope;
  {
    std::lock_guard lock(mutex_);
    if (auto it = plans_.find(id); it != plans_.end()) {
      plan = std::move(it->second);
      plans_.erase(it);
    }
    if (auto it = envelopes_.find(id); it != envelopes_.end()) {
      envelope = it->second;
      envelopes_.erase(it);
    }
  }
  if (!plan) {
    ev.code = ErrorCode::kBadInput;
    ev.message = "job " + std::to_string(id) + " has no plan";
    emit(std::move(ev));
    return;
  }
  if ((stream_ && stream_->stop_ramp) || pending_) {
    ev.code = ErrorCode::kBadInput;
    ev.message = stream_ && stream_->stop_ramp ? "a controlled stop is running"
                                               : "another job is already queued to follow";
    emit(std::move(ev));
    return;
  }
  // The gantry must still be where the plan starts (it may have been moved since planning); a
  // job that follows another must start where that one ends.
  const auto here = where_queued_motion_ends(0);
  for (int a = 0; a < plan->via_points.cols() && a < kMaxAxes; ++a) {
    if (std::fabs(plan_start(*plan, a) - here.position[a]) > config_.start_tolerance_mm) {
      ev.code = ErrorCode::kBadInput;
      ev.message = stream_ ? "axis " + axis_name(a) +
                                 " does not start where the job ahead of it ends; commit the job "
                                 "again"
                           : "axis " + axis_name(a) +
                                 " is no longer at the planned start; commit the job again";
      emit(std::move(ev));
      return;
    }
  }
  Stream s = make_stream(id, std::move(*plan));
  s.envelope = envelope;
  if (stream_) {
    // Buffered: its first setpoint goes into the ring right after the current job's last.
    pending_ = std::move(s);
    return;
  }
  begin_stream(std::move(s));
  fill_ring();
}

Streamer::Stream Streamer::make_stream(std::uint32_t id, Plan&& plan) {
  Stream s;
  s.job_id = id;
  // The copy kept for records is made before anything is queued: running out of memory here
  // refuses the start instead of leaving a job half queued.
  if (config_.keep_started) {
    s.record = std::make_shared<const Trajectory>(lay_out_whole(plan, solver_));
  }
  s.duration = plan_duration(plan);
  if (plan.laid_out()) {
    s.trajectory = std::move(plan.trajectory);
  } else {
    s.timing = std::make_shared<const Plan>(std::move(plan));
  }
  s.count = sample_count(s.duration, config_.period_s);
  return s;
}

void Streamer::begin_stream(Stream s) {
  stream_ = std::move(s);
  search_path_window_ = -2;
  // It starts from rest at the feed in force (a held motion's successor starts held): a rate
  // step at rest steps no velocity or acceleration.
  if (!config_.machine_limits.axes.empty()) {
    const double rate =
        held_ ? 0.0 : daemon::motion::start_rate(override_rate_, stream_->envelope.max_rate);
    if (rate != 1.0) {
      stream_->feed = daemon::motion::FeedProfile::constant(0.0, rate);
      stream_->warped = true;
    }
  }
  {
    std::lock_guard lock(mutex_);
    streaming_ = true;
    if (stream_->record) last_started_ = stream_->record;
    // A laid-out plan streams its own trajectory: the record is not needed beside it.
    if (!stream_->timing) stream_->record.reset();
  }
  StreamerEvent started;
  started.kind = StreamerEventKind::kStreaming;
  started.job_id = stream_->job_id;
  started.total_time = stream_->duration;
  emit(std::move(started));
}

bool Streamer::reach(Stream& s, double t) {
  const Plan& plan = *s.timing;
  if (s.window >= 0 && t <= s.window_start + s.trajectory.duration()) return true;
  while (s.window < plan.windows - 1) {
    if (s.window >= 0) s.window_start += s.trajectory.duration();
    ++s.window;
    if (!build_window(plan, s.window, solver_, s.trajectory)) return false;
    if (t <= s.window_start + s.trajectory.duration()) break;
  }
  return true;
}

Setpoint Streamer::setpoint_at(Stream& s, std::size_t i) {
  Setpoint p;
  p.job_id = s.job_id;
  p.index = static_cast<std::uint32_t>(i);
  p.count = static_cast<std::uint32_t>(s.count);
  // Job time: the plain sample times, or the warped time base of a feed override or hold (the
  // index still counts real cycles, so index x period is the real time since the first setpoint).
  daemon::motion::FeedState feed;
  bool last = i + 1 == s.count;
  if (!s.warped || s.stop_ramp) {
    p.t = sample_time(i, s.duration, config_.period_s);
  } else {
    feed = s.feed.at(static_cast<double>(i - s.feed_origin) * config_.period_s);
    p.t = std::min(feed.tau, s.duration);
    last = feed.tau >= s.duration;
  }
  p.rate = feed.r;
  // A timing-only plan: the window that holds the time, built once the stream reaches it (a
  // window of 4 segments takes microseconds, far less than the cycles it lasts). It was built
  // and checked at plan time, so it builds again.
  double local = p.t;
  const Trajectory* path = &s.trajectory;
  if (s.timing && s.timing->compact_cycles()) {
    // A compact cyclic plan: the kind the cycle at this time runs, read in place.
    const CyclePosition at = cycle_at(*s.timing, p.t);
    s.window = at.cycle;
    s.window_start = at.start;
    path = at.trajectory;
    local = at.local;
  } else if (s.timing) {
    (void)reach(s, p.t);
    local = std::clamp(p.t - s.window_start, 0.0, s.trajectory.duration());
  }
  const int k = path->segment_at(local);
  // On the warped time base the drive sees v = p' r, a = p'' r^2 + p' r',
  // j = p''' r^3 + 3 p'' r r' + p' r'' (docs/math.md, "Feed override").
  const double r = feed.r, dr = feed.dr, ddr = feed.ddr;
  for (int a = 0; a < path->axes() && a < kMaxAxes; ++a) {
    const AxisState st = path->state_in(k, a, local);
    p.position[a] = st.p;
    p.velocity[a] = st.v * r;
    p.acceleration[a] = st.a * r * r + st.v * dr;
    p.jerk[a] = st.j * r * r * r + 3 * st.a * r * dr + st.v * ddr;
  }
  if (i == 0) p.flags |= kFirstOfJob;
  if (last) p.flags |= kLastOfJob;
  if (s.stop_ramp) p.flags |= kStopRamp;
  return p;
}

void Streamer::fill_ring() {
  while (stream_ && ring_.queued() < config_.lead) {
    if (stream_->retry_feed) {
      // A change waiting for the ramp under way to end, or for the next window.
      Stream& s = *stream_;
      const double t_local = static_cast<double>(s.next - s.feed_origin) * config_.period_s;
      if (t_local >= s.feed.duration() && (s.retry_window < 0 || s.window != s.retry_window)) {
        apply_feed(s.retry_why, true, s.search_next >= 0);
      }
    }
    const Setpoint p = setpoint_at(*stream_, stream_->next);
    if (!ring_.push(p)) break;  // full: the RT loop has not caught up; try again next tick
    ++stream_->next;
    if (p.flags & kLastOfJob) {
      stream_->ended = true;
      if (!stream_->stop_ramp) last_end_ = p;
      StreamerEvent done;
      done.kind = StreamerEventKind::kStreamed;
      done.job_id = stream_->job_id;
      done.total_time = stream_->duration;
      emit(std::move(done));
      stream_.reset();
      // A buffered job never starts into a fault (e.g. an underrun that ended the job ahead).
      if (pending_ && shared_.fault.load(std::memory_order_acquire)) pending_.reset();
      if (pending_) {
        // The buffered job: no cycle between the two.
        Stream next = std::move(*pending_);
        pending_.reset();
        begin_stream(std::move(next));
        continue;
      }
      // The motion is over: a hold ends with it (the next job starts at the override).
      held_ = false;
      std::lock_guard lock(mutex_);
      streaming_ = false;
    }
  }
}

void Streamer::stop_now() {
  held_ = false;                               // a stop ends a hold too
  pending_.reset();                            // a job buffered behind this one is dropped with it
  if (!stream_ || stream_->stop_ramp) return;  // at rest already, or already stopping
  last_end_.reset();                           // the motion now ends where the ramp does
  // The ramp starts from the state of the next setpoint this thread would have queued, so the
  // stream the RT loop sees stays continuous in position, velocity and acceleration.
  const Setpoint from = setpoint_at(*stream_, stream_->next);
  CommandedState::Snapshot state;
  for (int a = 0; a < kMaxAxes; ++a) {
    state.position[a] = from.position[a];
    state.velocity[a] = from.velocity[a];
    state.acceleration[a] = from.acceleration[a];
  }
  state.job_id = from.job_id;
  state.index = from.index;
  StreamerEvent ev;
  ev.job_id = stream_->job_id;
  auto ramp = stop_planner_ ? stop_planner_(state)
                            : Result<Trajectory>(Error{ErrorCode::kBadInput, "no stop planner"});
  if (!ramp) {
    ev.kind = StreamerEventKind::kStopFailed;
    ev.code = ramp.error().code;
    ev.message = ramp.error().message;
    stream_.reset();
    {
      std::lock_guard lock(mutex_);
      streaming_ = false;
    }
    emit(std::move(ev));
    return;
  }
  Stream s;
  s.job_id = stream_->job_id;
  s.trajectory = std::move(ramp).value();
  s.duration = s.trajectory.duration();
  s.count = sample_count(s.duration, config_.period_s);
  s.stop_ramp = true;
  // The ramp's sample 0 is the state we start from, which is exactly the setpoint that would
  // have been queued next; it takes that slot.
  stream_ = std::move(s);
  ev.kind = StreamerEventKind::kStopRampQueued;
  ev.total_time = stream_->trajectory.duration();
  emit(std::move(ev));
  fill_ring();
}

}  // namespace gantry::runtime

namespace gantry::runtime {

daemon::motion::FeedEnvelope Streamer::envelope_of(const Plan& plan) const {
  const int axes =
      std::min<int>(static_cast<int>(plan.via_points.cols()), daemon::protocol::kMaxAxes);
  std::vector<double> peak[3];
  for (int d = 0; d < 3; ++d) peak[d].assign(axes, 0.0);
  const std::size_t known =
      std::min({plan.metrics.peak_velocity.size(), plan.metrics.peak_acceleration.size(),
                plan.metrics.peak_jerk.size()});
  if (!plan.laid_out() && known < static_cast<std::size_t>(axes)) {
    // No peaks to bound the ramps with: the job runs as planned, no override, no hold.
    daemon::motion::FeedEnvelope none;
    none.steady_rate = 1.0;
    none.max_rate = 0.0;
    return none;
  }
  for (int a = 0; a < axes; ++a) {
    for (int d = 0; d < 3; ++d) {
      if (plan.laid_out()) {
        // Exact, from the roots of the next derivative (an approach in front included).
        const ValueRange r = trajectory_range(plan.trajectory, a, static_cast<Derivative>(d + 1));
        peak[d][a] = std::max(std::fabs(r.min), std::fabs(r.max));
      } else {
        const std::vector<double>* m[3] = {
            &plan.metrics.peak_velocity, &plan.metrics.peak_acceleration, &plan.metrics.peak_jerk};
        peak[d][a] = a < static_cast<int>(m[d]->size()) ? (*m[d])[a] : 0.0;
      }
    }
  }
  return daemon::motion::feed_envelope(peak[0], peak[1], peak[2], config_.machine_limits);
}

double Streamer::feed_target(const Stream& s) const {
  // Unheld: the rate the job started at under the override (a plan without headroom at 100 %
  // runs at 100 % when the override asks for that much or more).
  return held_ ? 0.0 : daemon::motion::start_rate(override_rate_, s.envelope.max_rate);
}

void Streamer::apply_feed(const char* why, bool local, bool continuing) {
  if (!stream_ || stream_->stop_ramp || stream_->ended) return;
  Stream& s = *stream_;
  s.retry_feed = false;
  if (!continuing) {
    s.search_next = -1.0;  // a new command: any search under way is for an older one
    s.search_ms = 0.0;
  }
  StreamerEvent ev;
  ev.job_id = s.job_id;
  ev.kind = StreamerEventKind::kFeedRefused;
  if (config_.machine_limits.axes.empty()) {
    ev.message = std::string(why) + " refused: no machine limits configured";
    emit(std::move(ev));
    return;
  }
  const std::size_t i = s.next;
  const double t_local = static_cast<double>(i - s.feed_origin) * config_.period_s;
  daemon::motion::FeedState from;
  from.tau = sample_time(i, s.duration, config_.period_s);
  if (s.warped) from = s.feed.at(t_local);
  const double target = feed_target(s);
  if (from.r == target && from.dr == 0.0) {
    if (s.warped && s.feed.target() != target) {
      // A ramp announced but not begun (the wait of a local one): it is called off.
      s.feed = daemon::motion::FeedProfile::constant(from.tau, target);
      s.feed_origin = i;
      ev.kind = StreamerEventKind::kFeedChanged;
      ev.rate_from = ev.rate_to = target;
      ev.total_time = from.tau;
      ev.message = why;
      emit(std::move(ev));
    }
    return;
  }
  const double top = s.envelope.max_rate * (1 + 1e-12);
  if (local && (from.r > top || target > top)) {
    if (from.dr != 0.0) {
      // A climb under way (the only ramp above the plan's highest rate): the change follows when
      // it is over, at rate 100 %.
      s.retry_feed = true;
      s.retry_window = -1;
      s.retry_why = why;
      return;
    }
    apply_local_feed(s, from, target, why);
    return;
  }
  if (from.r > top && from.dr == 0.0) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "%s refused: the plan reaches the machine's %s on axis %s at 100 %%; the job "
                  "runs at 100 %% (plan it with lower limits to keep headroom)",
                  why, daemon::motion::to_string(s.envelope.bound),
                  axis_name(s.envelope.axis).c_str());
    ev.message = buf;
    emit(std::move(ev));
    return;
  }
  daemon::motion::FeedProfile next;
  const double brake = s.warped ? s.feed.bound_at(t_local) : 0.0;
  const double reach = std::min(target, s.envelope.max_rate);
  if (!daemon::motion::FeedProfile::change(from, reach, s.envelope, brake, next)) {
    ev.message = std::string(why) + " refused: no headroom for the ramp";
    emit(std::move(ev));
    return;
  }
  s.feed = next;
  s.feed_origin = i;
  s.warped = true;
  ev.kind = StreamerEventKind::kFeedChanged;
  ev.rate_from = from.r;
  ev.rate_to = reach;
  ev.ramp_s = next.duration();
  ev.total_time = from.tau;
  ev.message = why;
  emit(std::move(ev));
}

void Streamer::apply_local_feed(Stream& s, const daemon::motion::FeedState& from, double target,
                                const char* why) {
  namespace dm = daemon::motion;
  StreamerEvent ev;
  ev.job_id = s.job_id;
  ev.kind = StreamerEventKind::kFeedChanged;
  ev.local = true;
  ev.rate_from = from.r;
  ev.total_time = from.tau;
  ev.message = why;
  // The stretch of path the search may use: the whole plan (a timing-only one laid out for the
  // record), or else the window streaming now of a timing-only plan (its later windows are
  // searched when the stream reaches them).
  const bool whole = !s.timing || (s.record && s.record->segments() > 0);
  const Trajectory* path = !s.timing ? &s.trajectory : whole ? s.record.get() : nullptr;
  double offset = 0.0, end = s.duration;
  bool more_windows = false;
  if (!path) {
    // No laid-out copy of a timing-only plan (memory stays bounded): the window streaming now and
    // the next few, laid out for the search (memory for kSearchWindows windows, at a hold or a
    // resume only); later windows are searched when the stream reaches them.
    // A compact cyclic plan: the cycle streaming now and the next ones, at least
    // kSearchSegments segments of them.
    constexpr int kSearchWindows = 8, kSearchSegments = 32;
    const Plan& plan = *s.timing;
    const bool cycles = plan.compact_cycles();
    const int pieces = cycles ? plan.cycles : plan.windows;
    const int ahead =
        cycles ? std::max(2, kSearchSegments / std::max(1, plan.cycle_kinds.back().segments()))
               : kSearchWindows;
    // (a cycle: the one that holds the ramp's start, which may be past the setpoint queued last)
    const int first = cycles ? cycle_at(plan, from.tau).cycle : std::max(0, s.window);
    const int last = std::min(first + ahead - 1, pieces - 1);
    // Laid out once per window (cycle) and job: the slices of one search reuse it.
    const int key = cycles ? first : s.window;
    if (search_path_window_ != key) {
      search_path_ =
          cycles ? lay_out_cycles(plan, first, last) : lay_out_windows(plan, first, last, solver_);
      search_path_window_ = key;
    }
    path = &search_path_;
    offset = cycles ? cycle_start(plan, first) : s.window_start;
    end = std::min(s.duration, offset + search_path_.duration());
    more_windows = last < pieces - 1;
  }
  dm::FeedProfile next;
  const auto t0 = std::chrono::steady_clock::now();
  // In slices of kSearchStarts starts, one slice per setpoint queued: a long search never holds
  // up the ring (each slice is short against the ring's lead), and the next setpoints still run
  // at the rate in force meanwhile.
  constexpr int kSearchStarts = 12;
  const dm::LocalRamp found =
      headroom_.find(*path, offset, end, from, target, config_.machine_limits, next,
                     std::max(0.0, s.search_next), kSearchStarts);
  s.search_ms +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ev.search_ms = s.search_ms;
  if (found.unfinished) {
    s.search_next = found.next_start;
    s.retry_feed = true;
    s.retry_window = -1;
    s.retry_why = why;
    return;
  }
  s.search_next = -1.0;
  const std::size_t i = s.next;
  if (found.found) {
    s.feed = next;
    s.feed_origin = i;
    s.warped = true;
    ev.rate_to = target;
    ev.ramp_s = found.ramp_s;
    ev.wait_s = found.wait_s;
    ev.ramp_from = found.tau0;
    emit(std::move(ev));
    return;
  }
  if (target > from.r && from.r < s.envelope.max_rate && s.envelope.max_rate > 0) {
    // From rest where the path ahead leaves no headroom at 100 %: up to the plan's highest rate
    // (its global headroom allows that everywhere), and on to 100 % where the path allows.
    dm::FeedProfile up;
    if (dm::FeedProfile::change(from, s.envelope.max_rate, s.envelope, 0.0, up)) {
      s.feed = up;
      s.feed_origin = i;
      s.warped = true;
      s.retry_feed = true;
      s.retry_window = -1;
      s.retry_why = "climb";
      ev.local = false;
      ev.climb = true;
      ev.rate_to = s.envelope.max_rate;
      ev.ramp_s = up.duration();
      emit(std::move(ev));
      return;
    }
  }
  if (more_windows) {
    // Not in this window: the search goes on in the next one.
    s.retry_feed = true;
    s.retry_window = s.window;
    s.retry_why = why;
    return;
  }
  if (target < from.r) {
    // No stretch of path before the end leaves headroom for the ramp (a short move at a limit
    // throughout): the job comes to rest at its own end, which is the hold's end.
    ev.at_end = true;
    ev.rate_to = 0.0;
    ev.ramp_s = 0.0;
    ev.wait_s = from.r > 0 ? (s.duration - from.tau) / from.r : 0.0;
    ev.ramp_from = s.duration;
    emit(std::move(ev));
    return;
  }
  // A climb that found no headroom before the end: the job ends at the rate it runs at.
  ev.kind = StreamerEventKind::kFeedRefused;
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "%s: the path ahead leaves no headroom to reach %.0f %%; the job ends at %.0f %%",
                why, target * 100.0, from.r * 100.0);
  ev.message = buf;
  emit(std::move(ev));
}

}  // namespace gantry::runtime
