// Cyclic plans kept as their kinds of cycle (PlanOptions::lay_out = false, Plan::cycle_kinds):
// the same setpoints as the laid-out plan, each kind within the limits, the kinds meeting in
// one state at both kinds of seam, and a plan of 10^4 repetitions as small as one of 3.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gantry/cycle_walk.hpp"
#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"
#include "gantry/sampling.hpp"
#include "task_csv.hpp"

namespace gantry {
namespace {

constexpr double kPeriod = 0.001;

PlanRequest cyclic(const std::string& name, int repetitions, double boundary_vy = 0.0) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points = bench::read_task_csv(std::string(GANTRY_TASKS_DIR) + "/" + name + ".csv");
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.repetitions = repetitions;
  r.cycle_jerk = {800, -500, 0};
  r.cycle_velocity = {0, boundary_vy, 0};
  // One interpolation per cycle kind either way, so R = 1 is comparable too.
  r.options.windowing = PlanOptions::Windowing::kOff;
  return r;
}

Plan plan_of(PlanRequest r, bool lay_out) {
  r.options.lay_out = lay_out;
  auto p = plan_time_optimal(r);
  EXPECT_TRUE(p.is_ok()) << p.error().message;
  return p.is_ok() ? std::move(p).value() : Plan{};
}

std::vector<double> samples_of(const Trajectory& t) {
  std::vector<double> rows(sample_count(t.duration(), kPeriod) * sample_stride(t.axes()));
  rows.resize(sample(t, kPeriod, 0, rows) * sample_stride(t.axes()));
  return rows;
}

std::vector<double> samples_of(const Plan& plan) {
  const int axes = static_cast<int>(plan.via_points.cols());
  std::vector<double> rows(sample_count(cycles_duration(plan), kPeriod) * sample_stride(axes));
  // In chunks, as the streamer asks for them: a chunk boundary changes nothing.
  std::size_t done = 0;
  while (done * sample_stride(axes) < rows.size()) {
    const std::size_t want = std::min<std::size_t>(97, rows.size() / sample_stride(axes) - done);
    const std::size_t got = sample_cycles(
        plan, kPeriod, done,
        std::span(rows).subspan(done * sample_stride(axes), want * sample_stride(axes)));
    if (got == 0) break;
    done += got;
  }
  rows.resize(done * sample_stride(axes));
  return rows;
}

// The compact plan's setpoints against the laid-out plan's, column by column: equal within
// 1e-12 of the column's largest magnitude (the times t - cycle start and t - knot round
// differently, by ulps of t; how many values are bit-identical is printed).
TEST(CyclicPlan, CompactSetpointsEqualTheLaidOutOnes) {
  for (int R : {1, 2, 3, 7}) {
    const PlanRequest r = cyclic("square", R);
    const Plan laid = plan_of(r, true);
    const Plan compact = plan_of(r, false);
    ASSERT_TRUE(laid.laid_out());
    std::vector<double> a = samples_of(laid.trajectory), b;
    if (R == 1) {
      // One cycle has no kinds to keep: the plan is laid out whatever lay_out says.
      ASSERT_FALSE(compact.compact_cycles());
      b = samples_of(compact.trajectory);
    } else {
      ASSERT_TRUE(compact.compact_cycles());
      ASSERT_FALSE(compact.laid_out());
      EXPECT_EQ(compact.cycles, R);
      EXPECT_EQ(compact.cycle_kinds.size(), R == 2 ? 2u : 3u);
      b = samples_of(compact);
    }
    ASSERT_EQ(a.size(), b.size()) << "R = " << R;
    const std::size_t stride = sample_stride(3);
    std::vector<double> scale(stride, 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) {
      scale[i % stride] = std::max(scale[i % stride], std::fabs(a[i]));
    }
    std::size_t identical = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i] == b[i]) ++identical;
      const double rel = std::fabs(a[i] - b[i]) / std::max(scale[i % stride], 1e-300);
      worst = std::max(worst, rel);
      ASSERT_LE(rel, 1e-12) << "R = " << R << " sample " << i / stride << " column " << i % stride
                            << ": " << a[i] << " vs " << b[i];
    }
    std::printf("R = %d: %zu of %zu values bit-identical, largest difference %.3g relative\n", R,
                identical, a.size(), worst);
    // The metrics of the compact plan are those of all R cycles.
    EXPECT_NEAR(compact.metrics.duration, laid.metrics.duration, 1e-12 * laid.metrics.duration);
    for (int ax = 0; ax < 3; ++ax) {
      EXPECT_DOUBLE_EQ(compact.metrics.peak_velocity[ax], laid.metrics.peak_velocity[ax]);
      EXPECT_DOUBLE_EQ(compact.metrics.peak_acceleration[ax], laid.metrics.peak_acceleration[ax]);
      EXPECT_DOUBLE_EQ(compact.metrics.peak_jerk[ax], laid.metrics.peak_jerk[ax]);
      EXPECT_NEAR(compact.metrics.jerk_integral[ax], laid.metrics.jerk_integral[ax],
                  1e-12 * laid.metrics.jerk_integral[ax]);
    }
  }
}

// Every kind within the limits by its exact extrema, and p, v, a, j continuous to 1e-9 of the
// axis's limit (p: of the job's extent) where one cycle hands over to the next: first to
// middle, middle to middle, middle to last.
TEST(CyclicPlan, KindsAreWithinTheLimitsAndMeetInOneState) {
  const PlanRequest r = cyclic("circle", 5, 40.0);
  const Plan plan = plan_of(r, false);
  ASSERT_TRUE(plan.compact_cycles());
  ASSERT_EQ(plan.cycle_kinds.size(), 3u);
  for (const Trajectory& kind : plan.cycle_kinds) {
    const auto ex = extrema(kind);
    for (int a = 0; a < 3; ++a) {
      const AxisLimits& l = r.limits.axes[a];
      EXPECT_LE(std::max(ex[a].velocity.max, -ex[a].velocity.min), l.v_max * (1 + 1e-9));
      EXPECT_LE(std::max(ex[a].acceleration.max, -ex[a].acceleration.min), l.a_max * (1 + 1e-9));
      EXPECT_LE(std::max(ex[a].jerk.max, -ex[a].jerk.min), l.j_max * (1 + 1e-9));
    }
  }
  const double extent =
      (r.via_points.colwise().maxCoeff() - r.via_points.colwise().minCoeff()).maxCoeff();
  for (int c = 0; c + 1 < plan.cycles; ++c) {
    const Trajectory& left = plan.cycle_kinds[cycle_kind(plan, c)];
    const Trajectory& right = plan.cycle_kinds[cycle_kind(plan, c + 1)];
    for (int a = 0; a < 3; ++a) {
      const AxisState e = left.state(a, left.duration()), s = right.state(a, 0.0);
      const AxisLimits& l = r.limits.axes[a];
      EXPECT_NEAR(e.p, s.p, 1e-9 * extent) << "cycle " << c << " axis " << a;
      EXPECT_NEAR(e.v, s.v, 1e-9 * l.v_max) << "cycle " << c << " axis " << a;
      EXPECT_NEAR(e.a, s.a, 1e-9 * l.a_max) << "cycle " << c << " axis " << a;
      EXPECT_NEAR(e.j, s.j, 1e-9 * l.j_max) << "cycle " << c << " axis " << a;
      EXPECT_NEAR(s.j, r.cycle_jerk[a], 1e-9 * l.j_max);
      EXPECT_NEAR(s.v, r.cycle_velocity[a], 1e-9 * l.v_max);
    }
  }
}

// 10^4 repetitions: three kinds, no trajectory, the via points of one cycle; the walk finds
// every cycle's start and the very end, and the whole time is first + 9998 middle + last.
TEST(CyclicPlan, TenThousandRepetitionsKeepThreeCycles) {
  const int R = 10000;
  const Plan plan = plan_of(cyclic("square", R), false);
  ASSERT_TRUE(plan.compact_cycles());
  EXPECT_EQ(plan.trajectory.segments(), 0);
  ASSERT_EQ(plan.cycle_kinds.size(), 3u);
  const int seg = plan.cycle_kinds[0].segments();
  EXPECT_EQ(plan.via_points.rows(), seg + 1);
  const double f = plan.cycle_kinds[0].duration(), m = plan.cycle_kinds[1].duration(),
               l = plan.cycle_kinds[2].duration();
  EXPECT_NEAR(cycles_duration(plan), f + (R - 2) * m + l, 1e-12 * cycles_duration(plan));
  EXPECT_EQ(plan.metrics.duration, cycles_duration(plan));
  for (int c : {0, 1, 2, R / 2, R - 2, R - 1}) {
    const CyclePosition at = cycle_at(plan, cycle_start(plan, c));
    EXPECT_EQ(at.cycle, c);
    EXPECT_EQ(at.local, 0.0);
    EXPECT_EQ(at.trajectory, &plan.cycle_kinds[c == 0 ? 0 : c == R - 1 ? 2 : 1]);
  }
  const CyclePosition end = cycle_at(plan, cycles_duration(plan));
  EXPECT_EQ(end.cycle, R - 1);
  EXPECT_NEAR(end.local, l, 1e-12 * cycles_duration(plan));
  // The last setpoint is the job's end: back at the first via point, at rest.
  std::vector<double> row(sample_stride(3));
  const std::size_t last = sample_count(cycles_duration(plan), kPeriod) - 1;
  ASSERT_EQ(sample_cycles(plan, kPeriod, last, row), 1u);
  EXPECT_EQ(row[0], cycles_duration(plan));
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(row[1 + 4 * a], plan.via_points(0, a), 1e-7);
    EXPECT_NEAR(row[2 + 4 * a], 0.0, 1e-7);
  }
  // Laid out again in part (a stretch for a record or a search): the kinds' segments in order.
  const Trajectory stretch = lay_out_cycles(plan, R - 3, R - 1);
  EXPECT_EQ(stretch.segments(), 3 * seg);
  EXPECT_NEAR(stretch.duration(), 2 * m + l, 1e-12 * stretch.duration());
}

}  // namespace
}  // namespace gantry
