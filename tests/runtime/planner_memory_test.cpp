// The planner thread's boundary: a job that does not fit in memory is refused with a message,
// the thread lives on and plans the next job. Allocations above a limit fail here as they would
// on a machine short of memory (tests/support/alloc_counter).

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "alloc_counter.hpp"
#include "gantry/runtime/streamer.hpp"

namespace gantry::runtime {
namespace {

PlanRequest cyclic_job(int repetitions) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points.resize(5, 3);
  r.via_points << 0, 0, 0, 100, 0, 0, 100, 80, 0, 0, 80, 0, 0, 0, 0;
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  r.repetitions = repetitions;
  return r;
}

std::optional<StreamerEvent> wait_event(Streamer& s) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < give_up) {
    if (auto e = s.poll_event()) return e;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return std::nullopt;
}

TEST(PlannerMemory, AJobThatDoesNotFitIsRefusedAndTheThreadGoesOn) {
  SetpointRing ring(64);
  RtShared shared;
  StreamerConfig c;
  Streamer s(c, ring, shared, nullptr);
  s.start();
  // 4 x 20000 segments: the layout needs vectors of several MB; only 1 MB may be had.
  testing::set_allocation_limit(1 << 20);
  s.post_plan(1, cyclic_job(20000));
  auto e = wait_event(s);
  testing::set_allocation_limit(0);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, StreamerEventKind::kPlanFailed);
  EXPECT_EQ(e->job_id, 1u);
  EXPECT_EQ(e->message, "out of memory while planning 5 via points x 20000 repetitions");
  EXPECT_FALSE(s.has_plan(1));
  // The same thread plans the next job (and this one, with memory to spare).
  s.post_plan(2, cyclic_job(20000));
  e = wait_event(s);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, StreamerEventKind::kPlanned) << e->message;
  EXPECT_EQ(e->job_id, 2u);
  EXPECT_TRUE(s.has_plan(2));
  s.stop();
}

// The warm-up at the planner thread's start plans and discards: no event, no plan, and the
// first real job is planned as usual behind it.
TEST(PlannerWarmUp, LeavesNoPlanNorEventAndTheFirstJobFollows) {
  SetpointRing ring(64);
  RtShared shared;
  StreamerConfig c;
  c.warm_up_limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  Streamer s(c, ring, shared, nullptr);
  s.start();
  s.post_plan(7, cyclic_job(1));
  auto e = wait_event(s);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, StreamerEventKind::kPlanned) << e->message;
  EXPECT_EQ(e->job_id, 7u);
  EXPECT_FALSE(s.poll_event().has_value());
  EXPECT_TRUE(s.has_plan(7));
  EXPECT_FALSE(s.has_plan(0));
  EXPECT_EQ(ring.queued(), 0u);
  s.stop();
}

}  // namespace
}  // namespace gantry::runtime
