// What one job may cost (protocol/job_caps.hpp): the segment and duration caps at BEGIN and
// COMMIT, for job files handed to the state machine (gantryd --job), the lower bound of the
// duration against the planner's own plans, and the planned-duration check.

#include "gantry/protocol/job_caps.hpp"

#include <gtest/gtest.h>

#include <random>

#include "gantry/can/frame_text.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/protocol/job_assembler.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::protocol {
namespace {

// A cyclic job through the corners of a rectangle in the workspace, back to its start.
PlanRequest rectangle(int repetitions) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points.resize(5, 3);
  r.via_points << 0, 0, 0, 400, 0, 0, 400, 300, 0, 0, 300, 0, 0, 0, 0;
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  r.repetitions = repetitions;
  return r;
}

TEST(JobCaps, SegmentsAreRepetitionsTimesTheCycle) {
  EXPECT_EQ(job_segments(1000, 100000), 99'900'000);
  EXPECT_EQ(job_segments(4, 1), 3);
  EXPECT_EQ(job_segments(1, 5), 0);
}

TEST(JobCaps, TheIssuesJobIsRefusedBeforeAnythingIsLaidOut) {
  // 1000 via points x 100000 repetitions: a valid job file that made the planner allocate until
  // std::bad_alloc aborted the process.
  PlanRequest r;
  r.via_points = Eigen::MatrixXd::Zero(1000, 3);
  r.via_points(500, 0) = 10.0;
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  r.repetitions = 100000;
  auto v = check_job_caps(r, JobCaps{});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kTooManySegments);
  EXPECT_EQ(v->index, 100);  // 100000 segments / 999 per cycle
  EXPECT_EQ(v->message,
            "the job has 99900000 segments (999 per cycle x 100000 repetitions), more than "
            "max_job_segments = 100000 (at most 100 repetitions of this cycle)");
  // The same through the machine check that COMMIT, gantryd --job and submit() run.
  MachineEnvelope m = test::example_machine();
  auto w = check_job(r, m);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->code, ProtocolError::kTooManySegments);
  EXPECT_EQ(rejection_index(*w), 100);
  EXPECT_EQ(rejection_field(*w), kWholeFrame);
}

TEST(JobCaps, ExactlyAtTheCapIsAccepted) {
  JobCaps caps;
  caps.max_segments = 40;
  EXPECT_FALSE(check_job_caps(5, 10, caps));  // 4 x 10 = 40
  auto v = check_job_caps(5, 11, caps);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kTooManySegments);
  EXPECT_EQ(v->index, 10);
  caps.max_points = 4;
  v = check_job_caps(5, 1, caps);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kTooManyPoints);
  EXPECT_EQ(v->index, 4);
}

TEST(JobCaps, TheShortestDurationIsALowerBoundOfEveryPlan) {
  // The bound: each segment at least as long as its slowest axis at the velocity limit.
  EXPECT_NEAR(shortest_duration(rectangle(1)), (400 + 300 + 400 + 300) / 225.0, 1e-12);
  EXPECT_NEAR(shortest_duration(rectangle(3)), 3 * 1400 / 225.0, 1e-12);
  // Asymmetric limits: the direction of each move picks its side.
  PlanRequest a = rectangle(1);
  a.limits.axes[0].v_min = -100.0;
  EXPECT_NEAR(shortest_duration(a), (400 / 225.0) + (300 / 225.0) + (400 / 100.0) + (300 / 225.0),
              1e-12);
  // The planner never beats it, whatever the via points and the limits.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(0, 400), y(0, 300), z(-20, 120), v(50, 225);
  for (int k = 0; k < 12; ++k) {
    PlanRequest r;
    r.via_points.resize(4 + k % 4, 3);
    for (int i = 0; i < r.via_points.rows(); ++i) r.via_points.row(i) << x(rng), y(rng), z(rng);
    r.limits = Limits::symmetric(3, v(rng), 2400.0, 2400.0);
    r.options.max_evaluations = 400;
    auto plan = plan_time_optimal(r);
    ASSERT_TRUE(plan.is_ok()) << plan.error().message;
    EXPECT_LE(shortest_duration(r), plan.value().trajectory.duration() * (1 + 1e-12)) << k;
  }
  // Limits that are unusable give no bound (the machine check refuses them first).
  PlanRequest bad = rectangle(1);
  bad.limits.axes[1].v_max = 0.0;
  EXPECT_EQ(shortest_duration(bad), 0.0);
}

TEST(JobCaps, AJobThatCannotEndInTimeIsRefusedAtCommit) {
  JobCaps caps;
  caps.max_duration_s = 3600;
  // 1400 mm per cycle at 225 mm/s: at least 6.22 s a cycle, so 578 cycles fit in an hour.
  EXPECT_FALSE(check_job_caps(rectangle(578), caps));
  auto v = check_job_caps(rectangle(579), caps);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kJobTooLong);
  EXPECT_EQ(v->index, 578);
  EXPECT_EQ(v->message,
            "the job takes at least 3602.7 s (every segment at the velocity limit), more than "
            "max_job_duration_s = 3600.0 s");
}

TEST(JobCaps, ThePlannedDurationIsCheckedToo) {
  JobCaps caps;
  caps.max_duration_s = 10;
  EXPECT_FALSE(check_planned_duration(10.0, caps));
  auto v = check_planned_duration(10.5, caps);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kJobTooLong);
  EXPECT_EQ(v->message, "the planned job takes 10.5 s, more than max_job_duration_s = 10.0 s");
}

TEST(JobCaps, BeginIsRefusedWhenTheJobCannotFit) {
  AssemblerSettings s;
  s.machine = test::example_machine();
  JobAssembler a(s);
  // 1000 points x 101 repetitions = 100899 segments > 100000: field 6 (repetitions), index = the
  // most repetitions this cycle may have.
  auto step = a.accept(Begin{7, Method::k5455, 0, 1000, 101});
  ASSERT_TRUE(step.reply);
  EXPECT_EQ(std::get<Rejection>(*step.reply),
            (Rejection{7, 0x01, ProtocolError::kTooManySegments, 6, 100}));
  EXPECT_FALSE(a.open());
  step = a.accept(Begin{7, Method::k5455, 0, 1000, 100});
  ASSERT_TRUE(step.reply);
  EXPECT_TRUE(std::holds_alternative<Accepted>(*step.reply));
}

TEST(JobCaps, JobFilesHandedToTheDaemonMeetTheSameCaps) {
  // gantryd --job goes through AxisGroup::submit: max_job_points applies to it as on the bus.
  test::SessionMachine m(test::example_machine(), 10, 4);
  m.send(*can::parse_cansend("680#46.01"));
  BusJob job;
  job.id = 1;
  job.request.via_points = Eigen::MatrixXd::Zero(11, 3);
  job.request.via_points(5, 0) = 10.0;
  job.request.limits = test::example_machine().limits;
  auto out = m.run(m.group().submit(job));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(decode_reply(out[0]),
            Reply(Rejected{1, 0x40, ProtocolError::kTooManyPoints, kWholeFrame, 10}));
  job.request.via_points.conservativeResize(10, 3);
  job.request.repetitions = 20000;  // 9 x 20000 = 180000 segments
  out = m.run(m.group().submit(job));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(decode_reply(out[0]),
            Reply(Rejected{1, 0x40, ProtocolError::kTooManySegments, kWholeFrame, 11111}));
  EXPECT_EQ(m.group().current_job(), 0);
}

}  // namespace
}  // namespace gantry::daemon::protocol
