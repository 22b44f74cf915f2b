#pragma once
// The planner thread: plans committed jobs (core's time-optimal planner), samples a started
// job at the cycle period and keeps the setpoint ring filled `lead` setpoints ahead of the RT
// loop, and on a stop request splices a controlled stop ramp in at the next setpoint it would
// have pushed. Keeping the ring only a short lead ahead is what makes a stop take effect within
// that lead (e.g. 50 ms) while still riding out scheduling hiccups of this normal thread.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gantry/extrema.hpp"
#include "gantry/motion/feed_rate.hpp"
#include "gantry/motion/local_headroom.hpp"
#include "gantry/planner.hpp"
#include "gantry/result.hpp"
#include "gantry/runtime/rt_shared.hpp"
#include "gantry/runtime/setpoint_ring.hpp"

namespace gantry::runtime {

struct StreamerConfig {
  double period_s = 0.001;
  std::size_t lead = 50;  // setpoints kept queued ahead of the RT loop
  int axes = 3;
  double start_tolerance_mm = 1e-3;  // first via point vs commanded position
  // Workspace soft limits per axis [mm]: the whole planned path, not only its via points, must
  // stay inside (a path through via points can overshoot between them). Empty = no check.
  std::vector<double> workspace_min, workspace_max;
  // Limits of the warm-up jobs planned (and discarded) when the planner thread starts, so the
  // first real job does not pay the first-call costs (page faults in the optimiser's and the
  // solver's code, the heap's first growth). Empty = no warm-up.
  Limits warm_up_limits;
  // Windowed plans are kept as their timing only (PlanOptions::lay_out = false) and streamed
  // window by window, each built as the stream reaches it: memory does not grow with the job.
  // The workspace check still covers every window, at plan time. false: every plan laid out.
  bool stream_windows = false;
  // Keep the trajectory of the job started last for records (last_started()); a timing-only plan
  // is laid out for it, which costs memory in proportion to the job.
  bool keep_started = true;
  // The machine limits (the configuration's): the feed override's ramps keep every setpoint's
  // v, a and j within them (motion/feed_rate.hpp). Empty = no override (rate 1 always).
  Limits machine_limits;
};

enum class StreamerEventKind {
  kPlanned,         // total_time, virtual_points, evaluations, planning_ms valid
  kPlanFailed,      // code + message
  kStartRefused,    // code + message
  kStreaming,       // the first setpoint of the job was queued
  kStreamed,        // the last setpoint of the job was queued (done when the RT loop sends it)
  kStopRampQueued,  // a controlled stop ramp was queued in place of the rest of the job
  kStopFailed,      // no stop ramp could be planned (message); the ring runs dry -> hold
  kFeedChanged,     // the feed ramps from rate_from to rate_to in ramp_s (total_time: job time)
  kFeedRefused,     // a feed change could not be ramped (message): the rate stays
};

struct StreamerEvent {
  StreamerEventKind kind = StreamerEventKind::kPlanned;
  std::uint32_t job_id = 0;
  double total_time = 0.0;
  double planning_ms = 0.0;
  int virtual_points = 0;
  int evaluations = 0;
  // kPlanned: the windowed search's evaluation budget the job was planned with (0: none) and
  // whether a budget (that one, or max_evaluations) stopped the search before it converged.
  int windowed_budget = 0;
  bool budget_exhausted = false;
  bool prepended_start = false;  // the commanded position was added as a first via point
  double approach_s = 0.0;  // a cyclic job's approach to its first via point (0 = none), in total
  daemon::motion::FeedEnvelope feed;  // kPlanned: how far its feed may be raised
  // kPlanned of a job timed against vibration modes: the predicted residual of each mode on its
  // axis [mm], and the time of the time-optimal plan before the retiming (0: it needed none).
  std::vector<ModeResidual> residuals;
  double time_optimal_s = 0.0;
  double rate_from = 1.0, rate_to = 1.0, ramp_s = 0.0;  // kFeedChanged
  // kFeedChanged of a ramp bounded by the local headroom (motion/local_headroom.hpp): the job
  // runs on at its rate for wait_s before the ramp starts at job time ramp_from; at_end: no
  // stretch of path before the end left headroom, the job comes to rest at its own end, in
  // wait_s (ramp_s 0). climb: the ramp goes to the plan's highest rate first and on to rate_to
  // where the path ahead leaves headroom.
  double wait_s = 0.0, ramp_from = 0.0;
  double search_ms = 0.0;  // how long the search for the local headroom took
  bool local = false, at_end = false, climb = false;
  ErrorCode code = ErrorCode::kOk;
  std::string message;
};

// Plans a ramp from a state (p, v, a per axis) to rest within the limits.
using StopPlanner = std::function<Result<Trajectory>(const CommandedState::Snapshot&)>;

class Streamer {
 public:
  Streamer(const StreamerConfig& config, SetpointRing& ring, RtShared& shared,
           StopPlanner stop_planner);
  ~Streamer();

  void start();
  void stop();
  // Called on the planner thread after every event it emits, e.g. to wake the housekeeping
  // thread at once instead of at its next poll (set before start()).
  void set_event_hook(std::function<void()> hook) { event_hook_ = std::move(hook); }

  // Requests, from any normal thread; each is handled on the planner thread in order.
  // `after` != 0: the job is buffered behind job `after` (moving now) and planned from where that
  // job ends instead of from the commanded position.
  void post_plan(std::uint32_t job_id, PlanRequest request, std::uint32_t after = 0);
  // Starts the job; while another job streams, it is queued to follow that job's last setpoint
  // in the next cycle (it must start where that job ends).
  void post_start(std::uint32_t job_id);
  void post_stop();                        // controlled stop of the job streaming now, if any
  void post_forget(std::uint32_t job_id);  // drop a planned job (abort before start)
  void post_stall(int milliseconds);       // debug knob: the planner thread sleeps this long
  // Feed override (rate 0..1.5; the streaming job ramps to it, clamped to its headroom, unless
  // held; later jobs start at it), hold (ramp to rate 0 along the path) and resume (back to the
  // override). Each takes effect at the next setpoint queued: at most `lead` cycles after it is
  // posted (docs/job-protocol.md, "Feed override, hold and resume").
  void post_override(double rate);
  void post_hold();
  void post_resume();

  std::optional<StreamerEvent> poll_event();
  bool streaming() const;
  bool has_plan(std::uint32_t job_id) const;
  std::optional<Plan> plan_of(std::uint32_t job_id) const;  // for logs and checks
  // The trajectory of the job started last (not a stop ramp), for records and checks.
  std::optional<Trajectory> last_started() const;

 private:
  struct Stream {
    std::uint32_t job_id = 0;
    Trajectory trajectory;  // the whole move, or the window `window` of `timing`
    std::size_t next = 0;
    std::size_t count = 0;
    bool stop_ramp = false;
    double duration = 0.0;
    // A timing-only plan: its windows are built one after another into `trajectory`.
    std::shared_ptr<const Plan> timing;
    int window = -1;
    double window_start = 0.0;  // time of the first via point of `window` in the job
    // For last_started() (shared with it once the stream begins) and, for a timing-only plan,
    // the whole path a hold may search for headroom on (motion/local_headroom.hpp).
    std::shared_ptr<const Trajectory> record;
    // The warped time base: job time tau of setpoint i is feed.at((i - feed_origin) x period).
    // Not warped (rate 1 from the start, never changed): the plain sample times, as planned.
    daemon::motion::FeedEnvelope envelope;
    daemon::motion::FeedProfile feed = daemon::motion::FeedProfile::constant(0.0, 1.0);
    std::size_t feed_origin = 0;
    bool warped = false;
    bool ended = false;  // its last setpoint was queued
    // A feed change that waits: for the ramp under way to end (a hold during a climb), for the
    // plan's highest rate to be reached before the climb to 100 %, or (a timing-only plan) for
    // the next window, whose path may leave headroom where this one did not.
    bool retry_feed = false;
    int retry_window = -1;  // the window the search covered (-1: retry when the ramp ends)
    const char* retry_why = "";
    // A search for local headroom under way, in slices between setpoints: where it goes on
    // (< 0: none under way) and the time spent so far.
    double search_next = -1.0;
    double search_ms = 0.0;
  };
  enum class Op { kPlan, kStart, kStop, kForget, kStall, kOverride, kHold, kResume };
  struct Work {
    Op op;
    std::uint32_t job_id = 0;
    PlanRequest request;
    int ms = 0;
    std::uint32_t after = 0;
    double rate = 1.0;
  };

  void run();
  void warm_up();
  void handle(Work& w);
  void plan(std::uint32_t id, PlanRequest& req, std::uint32_t after);
  // Where the motion queued so far ends: the end of job `after` when it is streaming or was the
  // last one queued, else (no motion pending) the commanded position.
  CommandedState::Snapshot where_queued_motion_ends(std::uint32_t after) const;
  void begin_stream(Stream s);
  void start_job(std::uint32_t id);
  void stop_now();
  void fill_ring();
  void emit(StreamerEvent e);
  Setpoint setpoint_at(Stream& s, std::size_t i);
  void post(Work w);
  // The rate the streaming job should run at now (0 held, else the override clamped), and the
  // ramp of the stream to it from the next setpoint to be queued.
  double feed_target(const Stream& s) const;
  // `local`: a hold, resume or climb, which may use the local headroom of the path ahead (an
  // override uses the plan's global headroom only).
  void apply_feed(const char* why, bool local = false, bool continuing = false);
  // The ramp of `s` from `from` to `target` bounded by the local headroom; emits what it did.
  void apply_local_feed(Stream& s, const daemon::motion::FeedState& from, double target,
                        const char* why);
  daemon::motion::FeedEnvelope envelope_of(const Plan& plan) const;
  // Makes `trajectory` the window of `s` that holds job time t (forward only, as the stream
  // goes); false if it could not be built (it was built and checked at plan time).
  bool reach(Stream& s, double t);
  Stream make_stream(std::uint32_t id, Plan&& plan);
  // The start and end position of a plan (laid out or timing only).
  static double plan_start(const Plan& plan, int axis);
  static double plan_end(const Plan& plan, int axis);
  // The workspace check of a timing-only plan, window by window: ok when inside, else
  // kOutsideWorkspace naming the axis and the point (kInfeasible if a window cannot be built).
  Status workspace_violation(const Plan& plan);
  // Whether the lowest and highest point of every axis are inside the workspace: ok, or
  // kOutsideWorkspace naming the axis, the point, its time and the soft limit.
  Status outside_workspace(const std::vector<ValueRange>& range) const;

  StreamerConfig config_;
  SetpointRing& ring_;
  RtShared& shared_;
  StopPlanner stop_planner_;
  std::function<void()> event_hook_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Work> work_;
  std::deque<StreamerEvent> events_;
  std::map<std::uint32_t, Plan> plans_;
  std::map<std::uint32_t, daemon::motion::FeedEnvelope> envelopes_;  // of plans_
  std::shared_ptr<const Trajectory> last_started_;
  bool quit_ = false;
  std::thread thread_;

  // Planner thread only (streaming_ also read under mutex_).
  std::optional<Stream> stream_;
  std::optional<Stream> pending_;  // started behind stream_: takes over after its last setpoint
  bool streaming_ = false;
  // The last setpoint queued that ended a job (not a stop ramp): where a job buffered behind it
  // starts while the ring still drains.
  std::optional<Setpoint> last_end_;
  Interpolator solver_;     // builds the windows of timing-only plans
  Trajectory search_path_;  // windows ahead laid out for a hold's search (timing-only plans)
  // The window of the streaming job search_path_ was laid out from (-2: none; reset whenever a
  // stream begins, so a later job with the same id never finds an old path).
  int search_path_window_ = -2;
  daemon::motion::HeadroomSearch headroom_;  // its bins are made once, here
  double override_rate_ = 1.0;               // the commanded feed override
  bool held_ = false;
};

}  // namespace gantry::runtime
