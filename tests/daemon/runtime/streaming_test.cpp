// Streaming a windowed job window by window (StreamerConfig::stream_windows): the planner thread
// keeps the timing only, builds each window as the stream reaches it, and what reaches the ring
// is the laid-out plan's trajectory, setpoint for setpoint, in p, v, a and j. Once streaming, the
// planner thread allocates nothing: its memory cannot grow with the job's length. A cyclic job
// kept as its kinds of cycle streams the same way, cycle by cycle, and stops mid-cycle.
//
// GANTRY_STREAMING_POINTS sets the job's via points (default 400; 10^5 takes minutes).

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "alloc_counter.hpp"
#include "contour_jobs.hpp"
#include "gantry/controlled_stop.hpp"
#include "gantry/cycle_walk.hpp"
#include "gantry/runtime/streamer.hpp"
#include "gantry/sampling.hpp"

namespace gantry::runtime {
namespace {

int points() {
  const char* env = std::getenv("GANTRY_STREAMING_POINTS");
  return env != nullptr ? std::max(16, std::atoi(env)) : 400;
}

std::optional<StreamerEvent> wait_event(Streamer& s, StreamerEventKind kind) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(600);
  while (std::chrono::steady_clock::now() < give_up) {
    if (auto e = s.poll_event()) {
      if (e->kind == kind) return e;
      ADD_FAILURE() << "unexpected event " << static_cast<int>(e->kind) << ": " << e->message;
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::nullopt;
}

// The names `ps -L` shows (/proc/self/task/*/comm): one thread is named after its class.
bool thread_named(const std::string& name) {
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string line;
    if (std::getline(comm, line) && line == name) return true;
  }
  return false;
}

// Pops the whole job from the ring and expects every setpoint to be `plan`'s, in p, v, a and j
// at its sample time; the planner thread must allocate nothing from the 500th setpoint to two
// leads before the end (the end, with its event, is left out: an event is a queue entry).
void expect_the_ring_to_carry(const Trajectory& plan, SetpointRing& ring, const StreamerConfig& c) {
  const std::size_t count = sample_count(plan.duration(), c.period_s);
  std::size_t next = 0;
  bool counting = false;
  long allocations = -1;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(600);
  while (next < count && std::chrono::steady_clock::now() < give_up) {
    Setpoint p;
    if (!ring.pop(p)) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    ASSERT_EQ(p.index, next);
    ASSERT_EQ(p.count, count);
    const double t = sample_time(next, plan.duration(), c.period_s);
    ASSERT_NEAR(p.t, t, 1e-12 * (1.0 + t));
    for (int a = 0; a < 3; ++a) {
      const AxisState want = plan.state(a, t);
      ASSERT_NEAR(p.position[a], want.p, 1e-9 * (1.0 + std::abs(want.p))) << next;
      ASSERT_NEAR(p.velocity[a], want.v, 1e-9 * (1.0 + std::abs(want.v))) << next;
      ASSERT_NEAR(p.acceleration[a], want.a, 1e-9 * (1.0 + std::abs(want.a))) << next;
      ASSERT_NEAR(p.jerk[a], want.j, 1e-9 * (1.0 + std::abs(want.j))) << next;
    }
    ASSERT_EQ((p.flags & kFirstOfJob) != 0, next == 0);
    ASSERT_EQ((p.flags & kLastOfJob) != 0, next + 1 == count);
    ++next;
    if (next == 500) {
      test::start_counting_allocations();
      counting = true;
    }
    if (counting && next + 2 * c.lead == count) {
      allocations = test::stop_counting_allocations();
      counting = false;
    }
  }
  if (counting) allocations = test::stop_counting_allocations();
  EXPECT_EQ(next, count);
  EXPECT_EQ(allocations, 0) << "the planner thread allocated while streaming";
}

TEST(Streaming, ThePlannerThreadIsNamedAfterItsClass) {
  SetpointRing ring(16);
  RtShared shared;
  Streamer s(StreamerConfig{}, ring, shared, nullptr);
  EXPECT_FALSE(thread_named("streamer"));
  s.start();
  // The thread names itself first thing; give it a moment on a loaded machine.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!thread_named("streamer") && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(thread_named("streamer"));
  s.stop();
  EXPECT_FALSE(thread_named("streamer"));
}

// A spiral long enough to be planned in windows, starting where the (default) commanded position
// is: nothing is put in front of it.
PlanRequest spiral_job() {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points = bench::spiral(points());
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  const Eigen::RowVectorXd origin = r.via_points.row(0);
  r.via_points.rowwise() -= origin;
  return r;
}

TEST(Streaming, AWindowedJobStreamsAsItsLaidOutPlanWithoutAllocating) {
  const PlanRequest r = spiral_job();
  const auto whole = plan_time_optimal(r);
  ASSERT_TRUE(whole.is_ok()) << whole.error().message;
  ASSERT_EQ(std::string(planning_mode(whole.value())), "windowed");
  const Trajectory& plan = whole.value().trajectory;

  SetpointRing ring(4096);
  RtShared shared;
  StreamerConfig c;
  c.stream_windows = true;
  c.keep_started = false;
  c.lead = 200;
  Streamer s(c, ring, shared, nullptr);
  s.start();
  s.post_plan(1, r);
  auto e = wait_event(s, StreamerEventKind::kPlanned);
  ASSERT_TRUE(e);
  // The streamed plan sums its durations, the laid-out one accumulates its knots: equal to the
  // last bits or so, depending on how the compiler contracts the sums (ASan builds differ).
  EXPECT_NEAR(e->total_time, plan.duration(), 1e-12 * plan.duration());
  const auto kept = s.plan_of(1);
  ASSERT_TRUE(kept);
  EXPECT_FALSE(kept->laid_out());  // the timing only
  EXPECT_EQ(kept->durations, whole.value().durations);
  s.post_start(1);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kStreaming));
  EXPECT_FALSE(s.last_started());  // no record kept

  expect_the_ring_to_carry(plan, ring, c);
  EXPECT_TRUE(wait_event(s, StreamerEventKind::kStreamed));
  s.stop();
}

// Every setpoint the drive sees within the limits in v, a and j, and from one setpoint to the
// next no step in p, v or a beyond what v, a and j allow in a period.
void expect_within_the_limits(const std::vector<Setpoint>& seen, const Limits& limits, double dt) {
  for (std::size_t i = 0; i < seen.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const AxisLimits& l = limits.axes[a];
      const Setpoint& p = seen[i];
      ASSERT_LE(std::fabs(p.velocity[a]), l.v_max * (1 + 1e-9)) << i << " axis " << a;
      ASSERT_LE(std::fabs(p.acceleration[a]), l.a_max * (1 + 1e-9)) << i << " axis " << a;
      ASSERT_LE(std::fabs(p.jerk[a]), l.j_max * (1 + 1e-9)) << i << " axis " << a;
      if (i == 0) continue;
      const Setpoint& q = seen[i - 1];
      ASSERT_LE(std::fabs(p.position[a] - q.position[a]), l.v_max * dt * (1 + 1e-9)) << i;
      ASSERT_LE(std::fabs(p.velocity[a] - q.velocity[a]), l.a_max * dt * (1 + 1e-9)) << i;
      ASSERT_LE(std::fabs(p.acceleration[a] - q.acceleration[a]), l.j_max * dt * (1 + 1e-9)) << i;
    }
  }
}

// A cyclic job of a 5-point cycle, starting where the commanded position is (the origin).
PlanRequest cyclic_job(int repetitions) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points.resize(5, 3);
  r.via_points << 0, 0, 0, 100, 0, 0, 100, 80, 0, 0, 80, 0, 0, 0, 0;
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  r.repetitions = repetitions;
  r.cycle_jerk = {600, -400, 0};
  return r;
}

// Kept as its kinds of cycle (PlanOptions::lay_out = false), a cyclic job reaches the ring as
// the laid-out plan, setpoint for setpoint in p, v, a and j, and the planner thread allocates
// nothing while it streams, cycle after cycle.
TEST(Streaming, ACyclicJobStreamsAsItsLaidOutPlanWithoutAllocating) {
  const PlanRequest r = cyclic_job(40);
  const auto whole = plan_time_optimal(r);
  ASSERT_TRUE(whole.is_ok()) << whole.error().message;
  const Trajectory& plan = whole.value().trajectory;

  SetpointRing ring(4096);
  RtShared shared;
  StreamerConfig c;
  c.stream_windows = true;
  c.keep_started = false;
  c.lead = 200;
  Streamer s(c, ring, shared, nullptr);
  s.start();
  s.post_plan(1, r);
  auto e = wait_event(s, StreamerEventKind::kPlanned);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->total_time, plan.duration(), 1e-12 * plan.duration());
  const auto kept = s.plan_of(1);
  ASSERT_TRUE(kept);
  EXPECT_FALSE(kept->laid_out());
  ASSERT_TRUE(kept->compact_cycles());
  EXPECT_EQ(kept->cycle_kinds.size(), 3u);
  EXPECT_EQ(kept->cycles, 40);
  s.post_start(1);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kStreaming));

  expect_the_ring_to_carry(plan, ring, c);
  EXPECT_TRUE(wait_event(s, StreamerEventKind::kStreamed));
  s.stop();
}

// A cyclic job of 1000 repetitions stopped in its third cycle ends at rest within the lead and
// the stop ramp's time, and every setpoint the drive sees (p, v, a, j) stays within the limits,
// with p, v and a following from one another across the cycle period.
TEST(Streaming, ACyclicJobOfManyRepetitionsStopsMidCycleWithinTheLimits) {
  const PlanRequest r = cyclic_job(1000);
  const Limits limits = r.limits;
  SetpointRing ring(4096);
  RtShared shared;
  StreamerConfig c;
  c.stream_windows = true;
  c.keep_started = false;
  c.lead = 50;
  auto stop_planner = [limits](const CommandedState::Snapshot& st) -> Result<Trajectory> {
    std::array<AxisMotion, 3> start{};
    for (int a = 0; a < 3; ++a) start[a] = {st.position[a], st.velocity[a], st.acceleration[a]};
    const auto stop = plan_controlled_stop(start, limits);
    if (!stop.within_limits) return Error{ErrorCode::kInfeasible, "no stop ramp"};
    return stop.to_trajectory();
  };
  Streamer s(c, ring, shared, stop_planner);
  s.start();
  s.post_plan(1, r);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kPlanned));
  const auto kept = s.plan_of(1);
  ASSERT_TRUE(kept && kept->compact_cycles());
  // Mid-way through the third cycle (a middle one), away from its via points.
  const double stop_at = cycle_start(*kept, 2) + 0.37 * kept->cycle_kinds[1].duration();
  s.post_start(1);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kStreaming));

  std::vector<Setpoint> seen;
  bool stopped = false;
  double ramp_s = -1.0;
  std::size_t stop_posted_at = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < give_up) {
    if (auto ev = s.poll_event()) {
      if (ev->kind == StreamerEventKind::kStopRampQueued) ramp_s = ev->total_time;
    }
    Setpoint p;
    if (!ring.pop(p)) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
      continue;
    }
    seen.push_back(p);
    if (!stopped && p.t >= stop_at) {
      s.post_stop();
      stopped = true;
      stop_posted_at = seen.size();
    }
    if (p.flags & kLastOfJob) break;
  }
  ASSERT_TRUE(stopped);
  ASSERT_FALSE(seen.empty());
  const Setpoint& end = seen.back();
  ASSERT_TRUE(end.flags & kStopRamp) << "the job ran to its end instead of stopping";
  while (ramp_s < 0) {
    auto ev = wait_event(s, StreamerEventKind::kStopRampQueued);
    ASSERT_TRUE(ev);
    ramp_s = ev->total_time;
  }
  // Within the setpoints already queued (the lead, plus the one being made) and the ramp.
  const double after_s = static_cast<double>(seen.size() - stop_posted_at) * c.period_s;
  EXPECT_LE(after_s, (c.lead + 2) * c.period_s + ramp_s + c.period_s);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(end.velocity[a], 0.0, 1e-9);
    EXPECT_NEAR(end.acceleration[a], 0.0, 1e-9);
  }
  expect_within_the_limits(seen, limits, c.period_s);
  s.stop();
}

// A hold in the middle of a cyclic job of many repetitions: the feed ramps to 0 along the path
// (searching the cycles ahead for headroom, laid out from the kinds), the axes come to rest
// and stay there, and every setpoint on the way is within the limits in v, a, j and its steps.
TEST(Streaming, ACyclicJobOfManyRepetitionsHoldsMidCycleWithinTheLimits) {
  const PlanRequest r = cyclic_job(1000);
  const Limits limits = r.limits;
  SetpointRing ring(4096);
  RtShared shared;
  StreamerConfig c;
  c.stream_windows = true;
  c.keep_started = false;
  c.lead = 50;
  c.machine_limits = limits;
  Streamer s(c, ring, shared, nullptr);
  s.start();
  s.post_plan(1, r);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kPlanned));
  const auto kept = s.plan_of(1);
  ASSERT_TRUE(kept && kept->compact_cycles());
  const double hold_at = cycle_start(*kept, 3) + 0.41 * kept->cycle_kinds[1].duration();
  s.post_start(1);
  ASSERT_TRUE(wait_event(s, StreamerEventKind::kStreaming));
  std::vector<Setpoint> seen;
  bool held = false;
  std::size_t at_rest = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < give_up && at_rest < 200) {
    Setpoint p;
    if (!ring.pop(p)) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
      continue;
    }
    ASSERT_FALSE(p.flags & kLastOfJob) << "the job ran to its end instead of holding";
    seen.push_back(p);
    if (!held && p.t >= hold_at) {
      s.post_hold();
      held = true;
    }
    const bool still =
        p.rate == 0.0 &&
        std::fabs(p.velocity[0]) + std::fabs(p.velocity[1]) + std::fabs(p.velocity[2]) == 0.0;
    at_rest = still ? at_rest + 1 : 0;
  }
  ASSERT_TRUE(held);
  ASSERT_EQ(at_rest, 200u) << "the hold did not bring the axes to rest";
  // The plan is at the machine's velocity somewhere, so the hold was a local ramp: found on the
  // cycles ahead of the one streaming.
  bool local_ramp = false;
  while (auto ev = s.poll_event()) {
    if (ev->kind == StreamerEventKind::kFeedChanged && ev->rate_to == 0.0) local_ramp = ev->local;
  }
  EXPECT_TRUE(local_ramp);
  EXPECT_GT(seen.back().t, hold_at);  // held in the cycle it was posted in or after
  expect_within_the_limits(seen, limits, c.period_s);
  s.stop();
}

// The path check at plan time, on a timing-only plan (window by window) and on a laid-out one:
// a workspace 1 mm short of the job's largest x refuses it as outside the workspace, naming the
// axis.
TEST(Streaming, APathOutsideTheWorkspaceIsRefusedAsSuch) {
  const PlanRequest r = spiral_job();
  const double x_max = r.via_points.col(0).maxCoeff();
  for (const bool windows : {true, false}) {
    SetpointRing ring(64);
    RtShared shared;
    StreamerConfig c;
    c.stream_windows = windows;
    c.workspace_min = {-1e6, -1e6, -1e6};
    c.workspace_max = {x_max - 1.0, 1e6, 1e6};
    Streamer s(c, ring, shared, nullptr);
    s.start();
    s.post_plan(1, r);
    const auto e = wait_event(s, StreamerEventKind::kPlanFailed);
    ASSERT_TRUE(e) << "stream_windows " << windows;
    EXPECT_EQ(e->code, ErrorCode::kOutsideWorkspace) << e->message;
    EXPECT_EQ(e->message.rfind("the planned path leaves the workspace on axis x: ", 0), 0u)
        << e->message;
    EXPECT_FALSE(s.plan_of(1));  // nothing kept to start
    s.stop();
  }
}

}  // namespace
}  // namespace gantry::runtime
