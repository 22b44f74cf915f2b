// Streaming a windowed job window by window (StreamerConfig::stream_windows): the planner thread
// keeps the timing only, builds each window as the stream reaches it, and what reaches the ring
// is the laid-out plan's trajectory, setpoint for setpoint, in p, v, a and j. Once streaming, the
// planner thread allocates nothing: its memory cannot grow with the job's length.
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
    // Every window after the first few is built into storage the stream already has (the end,
    // with its event, is left out: an event is a queue entry).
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
  EXPECT_TRUE(wait_event(s, StreamerEventKind::kStreamed));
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
