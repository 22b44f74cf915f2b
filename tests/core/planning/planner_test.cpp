// Tests of the time-optimal planner (core/include/gantry/planner.hpp).
//
// GANTRY_PLANNING_CASES sets the number of random jobs of the feasibility sweep (default 2400;
// use a few hundred under sanitizers).

#include "gantry/planner.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "gantry/extrema.hpp"
#include "random_limits.hpp"
#include "search_alternatives.hpp"
#include "task_csv.hpp"

namespace gantry {
namespace {

using ::testing::HasSubstr;

Limits table2() { return Limits::symmetric(3, 225, 2400, 2400); }

PlanRequest point_to_point(Method m, double x, double y, double z) {
  PlanRequest r;
  r.method = m;
  r.via_points.resize(2, 3);
  r.via_points << 0, 0, 0, x, y, z;
  r.limits = table2();
  return r;
}

PlanRequest task(const std::string& name, Method m) {
  PlanRequest r;
  r.method = m;
  r.via_points = bench::read_task_csv(std::string(GANTRY_TASKS_DIR) + "/" + name + ".csv");
  r.limits = table2();
  return r;
}

// Independent check of the limits from the exact extrema (not through check_limits).
::testing::AssertionResult within_limits(const Trajectory& tr, const Limits& lim, double tol) {
  const auto ex = extrema(tr);
  for (int a = 0; a < tr.axes(); ++a) {
    const AxisLimits& l = lim.axes[a];
    const ValueRange* r[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
    const double hi[3] = {l.v_max, l.a_max, l.j_max}, lo[3] = {l.v_min, l.a_min, l.j_min};
    for (int q = 0; q < 3; ++q) {
      if (r[q]->max > hi[q] * (1 + tol) || r[q]->min < lo[q] * (1 + tol)) {
        return ::testing::AssertionFailure()
               << "axis " << a << " derivative " << q + 1 << " range [" << r[q]->min << ", "
               << r[q]->max << "] limits [" << lo[q] << ", " << hi[q] << "]";
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// Largest peak / limit over all axes and derivatives: 1 for a tight plan.
double tightness(const Trajectory& tr, const Limits& lim) {
  const auto ex = extrema(tr);
  double worst = 0.0;
  for (int a = 0; a < tr.axes(); ++a) {
    const AxisLimits& l = lim.axes[a];
    const ValueRange* r[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
    const double hi[3] = {l.v_max, l.a_max, l.j_max}, lo[3] = {l.v_min, l.a_min, l.j_min};
    for (int q = 0; q < 3; ++q) {
      worst = std::max({worst, r[q]->max / hi[q], r[q]->min / lo[q]});
    }
  }
  return worst;
}

// The via points of the request are passed, in order, at knot times of the plan.
void expect_passes_via_points(const PlanRequest& r, const Plan& p) {
  int row = 0;
  for (int i = 0; i < r.via_points.rows(); ++i) {
    while (row < p.via_points.rows() &&
           std::find(p.virtual_rows.begin(), p.virtual_rows.end(), row) != p.virtual_rows.end()) {
      ++row;
    }
    ASSERT_LT(row, p.via_points.rows());
    const int k = std::min(row, p.trajectory.segments() - 1);
    const double t = p.trajectory.knot(row);
    for (int a = 0; a < r.via_points.cols(); ++a) {
      EXPECT_NEAR(p.trajectory.state_in(k, a, t).p, r.via_points(i, a),
                  1e-7 * (1 + std::fabs(r.via_points(i, a))))
          << "via point " << i << " axis " << a;
    }
    ++row;
  }
}

struct RandomJob {
  std::mt19937 rng;
  std::uniform_real_distribution<double> u01{0.0, 1.0};
  explicit RandomJob(unsigned seed) : rng(seed) {}
  double uni(double lo, double hi) { return lo + (hi - lo) * u01(rng); }

  // Random via points in a 600 mm cube and random asymmetric limits per axis.
  PlanRequest make(Method m, int axes, int points) {
    PlanRequest r;
    r.method = m;
    r.via_points.resize(points, axes);
    for (int i = 0; i < points; ++i) {
      for (int a = 0; a < axes; ++a) r.via_points(i, a) = uni(-300, 300);
    }
    r.limits =
        testing::random_asymmetric_limits(axes, [&](double lo, double hi) { return uni(lo, hi); });
    return r;
  }
};

// ---- refusals ------------------------------------------------------------------------------

TEST(PlannerRefuses, BoundaryVelocityAboveLimit) {
  PlanRequest r = task("square", Method::k5455);
  r.start.velocity = {0, 300, 0};
  const auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kInfeasible);
  EXPECT_THAT(p.error().message, HasSubstr("axis y"));
  EXPECT_THAT(p.error().message, HasSubstr("velocity"));
  EXPECT_THAT(p.error().message, HasSubstr("300"));
  EXPECT_THAT(p.error().message, HasSubstr("225"));
}

TEST(PlannerRefuses, BoundaryAccelerationBelowAsymmetricLimit) {
  PlanRequest r = task("square", Method::k445);
  r.limits.axes[2].a_min = -1000;
  r.end.acceleration = {0, 0, -1500};
  const auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kInfeasible);
  EXPECT_THAT(p.error().message, HasSubstr("end acceleration of axis z"));
  EXPECT_THAT(p.error().message, HasSubstr("-1500"));
  EXPECT_THAT(p.error().message, HasSubstr("a_min = -1000"));
}

TEST(PlannerRefuses, BoundaryJerkAboveLimit) {
  PlanRequest r = task("square", Method::k5455);
  r.end.jerk = {5000, 0, 0};
  const auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kInfeasible);
  EXPECT_THAT(p.error().message, HasSubstr("end jerk of axis x"));
}

TEST(PlannerRefuses, VelocityAtLimitPushedBeyondByAcceleration) {
  PlanRequest r = task("square", Method::k545);
  r.start.velocity = {225, 0, 0};
  r.start.acceleration = {100, 0, 0};
  const auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kInfeasible);
  EXPECT_THAT(p.error().message, HasSubstr("at its limit"));
  EXPECT_THAT(p.error().message, HasSubstr("axis x"));
}

TEST(PlannerRefuses, JerkTheMethodCannotImpose) {
  PlanRequest r = task("square", Method::k434);
  r.start.jerk = {0, 0, 0};
  auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBoundaryNotImposable);
  r = task("square", Method::k545);
  r.end.jerk = {10, 0, 0};
  p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBoundaryNotImposable);
}

TEST(PlannerRefuses, BadLimits) {
  PlanRequest r = task("square", Method::k5455);
  r.limits.axes[1].v_min = 10;  // must be negative
  auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBadLimits);
  EXPECT_THAT(p.error().message, HasSubstr("axis y"));
  r = task("square", Method::k5455);
  r.limits.axes[0].j_max = std::nan("");
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadLimits);
  r = task("square", Method::k5455);
  r.limits.axes.pop_back();
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kDimensionMismatch);
  EXPECT_TRUE(validate_limits(table2(), 3).is_ok());
  EXPECT_EQ(validate_limits(table2(), 2).code(), ErrorCode::kDimensionMismatch);
}

TEST(PlannerRefuses, MalformedRequests) {
  PlanRequest r = task("square", Method::k5455);
  r.via_points.conservativeResize(1, 3);
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kTooFewViaPoints);

  r = task("square", Method::k5455);
  r.via_points(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadPosition);

  r = task("square", Method::k5455);
  r.options.max_evaluations = 0;
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadInput);

  r = task("square", Method::k5455);
  r.options.extra_virtual_points = -1;
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadInput);

  r = task("square", Method::k5455);
  r.repetitions = 0;
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadInput);

  r = task("square", Method::k5455);
  r.start.velocity = {1, 2};
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kDimensionMismatch);

  r = task("square", Method::k5455);
  r.start.acceleration = {0, std::nan(""), 0};
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadBoundary);

  r = task("square", Method::k5455);
  r.via_points.setConstant(5.0);
  const auto p = plan_time_optimal(r);
  EXPECT_EQ(p.error().code, ErrorCode::kBadInput);
  EXPECT_THAT(p.error().message, HasSubstr("no motion"));
}

TEST(PlannerRefuses, CyclicJobs) {
  for (Method m : {Method::k434, Method::k445, Method::k545}) {
    PlanRequest r = task("square", m);
    r.repetitions = 3;
    const auto p = plan_time_optimal(r);
    ASSERT_FALSE(p.is_ok()) << to_string(m);
    EXPECT_EQ(p.error().code, ErrorCode::kBoundaryNotImposable);
    EXPECT_THAT(p.error().message, HasSubstr("5455"));
  }
  PlanRequest r = task("pick_and_place", Method::k5455);  // does not return to its start
  r.repetitions = 2;
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kBadInput);

  r = task("square", Method::k5455);
  r.repetitions = 2;
  r.cycle_jerk = {1, 2};
  EXPECT_EQ(plan_time_optimal(r).error().code, ErrorCode::kDimensionMismatch);
  r.cycle_jerk = {3000, 0, 0};
  const auto p = plan_time_optimal(r);
  EXPECT_EQ(p.error().code, ErrorCode::kInfeasible);
  EXPECT_THAT(p.error().message, HasSubstr("cycle boundary jerk of axis x"));
}

TEST(PlannerRefuses, BudgetTooSmallForAnyFeasiblePlan) {
  PlanRequest r = task("square", Method::k5455);
  r.start.velocity = {100, 0, 0};  // not a pure time scaling: feasibility must be searched
  r.options.max_evaluations = 1;
  const auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBudgetExhausted);
}

// ---- check_limits --------------------------------------------------------------------------

TEST(CheckLimits, NamesTheViolatedConstraint) {
  PlanRequest r = task("triangle", Method::k5455);
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  EXPECT_TRUE(check_limits(p.value().trajectory, r.limits).is_ok());
  Limits tighter = r.limits;
  tighter.axes[1].a_max = 0.5 * p.value().metrics.peak_acceleration[1];
  tighter.axes[1].a_min = -tighter.axes[1].a_max;
  const Status s = check_limits(p.value().trajectory, tighter);
  ASSERT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), ErrorCode::kInfeasible);
  EXPECT_THAT(s.message(), HasSubstr("axis y acceleration"));
  EXPECT_THAT(s.message(), HasSubstr("t = "));
}

// ---- optimality and determinism ------------------------------------------------------------

TEST(Planner, RestToRestPlansAreTightAndCannotBeShortened) {
  for (const char* name : {"pick_and_place", "triangle", "square", "circle"}) {
    for (Method m : kAllMethods) {
      const PlanRequest r = task(name, m);
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok()) << name << " " << to_string(m) << ": " << p.error().message;
      const Plan& plan = p.value();
      EXPECT_TRUE(within_limits(plan.trajectory, r.limits, 1e-9)) << name << " " << to_string(m);
      EXPECT_NEAR(tightness(plan.trajectory, r.limits), 1.0, 1e-9) << name << " " << to_string(m);
      // The same shape 0.1 % faster breaks a limit: the time scaling is used to the end.
      std::vector<double> faster = plan.durations;
      for (double& t : faster) t *= 0.999;
      Interpolator solver;
      Trajectory tr;
      ASSERT_TRUE(solver.build(m, plan.via_points, faster, {}, {}, tr).is_ok());
      EXPECT_FALSE(check_limits(tr, r.limits).is_ok());
      EXPECT_NEAR(plan.metrics.duration, plan.trajectory.duration(), 1e-12);
      EXPECT_LE(plan.evaluations, r.options.max_evaluations);
      expect_passes_via_points(r, plan);
    }
  }
}

TEST(Planner, Deterministic) {
  for (Method m : kAllMethods) {
    PlanRequest r = task("pick_and_place", m);
    const auto a = plan_time_optimal(r), b = plan_time_optimal(r);
    ASSERT_TRUE(a.is_ok() && b.is_ok());
    EXPECT_EQ(a.value().durations, b.value().durations) << to_string(m);
    EXPECT_EQ(a.value().evaluations, b.value().evaluations);
    r.start.velocity = {20, -10, 5};
    if (can_impose_start_jerk(m)) r.start.jerk = {100, 0, -50};
    const auto c = plan_time_optimal(r), d = plan_time_optimal(r);
    ASSERT_TRUE(c.is_ok() && d.is_ok()) << c.error().message;
    EXPECT_EQ(c.value().durations, d.value().durations) << to_string(m);
  }
}

// Total times of the published tasks (docs/planning.md); a change here is a change of the
// optimiser's results and must be explained.
TEST(Planner, RegressionTotalTimes) {
  struct Case {
    const char* task;
    Method m;
    double total;
  };
  const Case cases[] = {
#include "regression_values.inc"
  };
  for (const Case& c : cases) {
    const auto p = plan_time_optimal(task(c.task, c.m));
    ASSERT_TRUE(p.is_ok());
    EXPECT_NEAR(p.value().metrics.duration, c.total, 1e-4 * c.total)
        << c.task << " " << to_string(c.m);
  }
}

TEST(Planner, EqualisationHandsOverToSlsqp) {
  // On the quartic chain equalisation creeps (pick-and-place 5455: 60 accepted steps, 79
  // evaluations in all before it stopped early); SLSQP reaches the same plan from its first
  // small step. The global plans of 445 / 545 / 5455 keep their totals (RegressionTotalTimes
  // has the defaults) in a fraction of the evaluations.
  const struct {
    Method m;
    double total;
  } cases[] = {{Method::k445, 4.8717885}, {Method::k545, 5.2669180}, {Method::k5455, 5.6553329}};
  for (const auto& c : cases) {
    PlanRequest r = task("pick_and_place", c.m);
    r.options.windowing = PlanOptions::Windowing::kOff;
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    EXPECT_NEAR(p.value().metrics.duration, c.total, 1e-6 * c.total) << to_string(c.m);
    EXPECT_LE(p.value().evaluations, 30) << to_string(c.m);
    EXPECT_FALSE(p.value().budget_exhausted) << to_string(c.m);
    EXPECT_TRUE(within_limits(p.value().trajectory, r.limits, 1e-9)) << to_string(c.m);
  }
}

TEST(Planner, BudgetExhaustedStillFeasible) {
  // With exact gradients SLSQP reaches the circle's optimum in about 40 of its 84
  // evaluations (the rest confirm convergence), so the budget here is well below that.
  PlanRequest r = task("circle", Method::k5455);
  r.options.max_evaluations = 15;
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  EXPECT_TRUE(p.value().budget_exhausted);
  EXPECT_LE(p.value().evaluations, 15);
  EXPECT_TRUE(within_limits(p.value().trajectory, r.limits, 1e-9));
  const auto full = plan_time_optimal(task("circle", Method::k5455));
  ASSERT_TRUE(full.is_ok());
  EXPECT_FALSE(full.value().budget_exhausted);
  EXPECT_LT(full.value().metrics.duration, p.value().metrics.duration);
}

TEST(Planner, NeverSpendsMoreThanItsBudget) {
  for (int budget : {1, 2, 5, 17, 60, 300}) {
    for (Method m : kAllMethods) {
      for (bool boundary : {false, true}) {
        PlanRequest r = task("pick_and_place", m);
        if (boundary) r.start.velocity = {20, 10, 0};
        // What the global plan needs with the default budget (kAuto plans below 200 globally
        // only): a smaller budget must run out, below 60 (above, the budget lengthens
        // equalisation, budget / 4 steps, and the plan may converge differently).
        PlanRequest global = r;
        global.options.windowing = PlanOptions::Windowing::kOff;
        const auto unbounded = plan_time_optimal(global);
        ASSERT_TRUE(unbounded.is_ok()) << unbounded.error().message;
        const int needed = unbounded.value().evaluations;
        r.options.max_evaluations = budget;
        const auto p = plan_time_optimal(r);
        if (!p.is_ok()) {
          EXPECT_EQ(p.error().code, ErrorCode::kBudgetExhausted) << p.error().message;
          continue;
        }
        EXPECT_LE(p.value().evaluations, budget) << to_string(m) << " " << boundary;
        EXPECT_TRUE(within_limits(p.value().trajectory, r.limits, 1e-9));
        if (budget < std::min(60, needed)) {
          EXPECT_TRUE(p.value().budget_exhausted)
              << to_string(m) << " " << boundary << " " << budget << " of " << needed;
        }
      }
    }
  }
}

// ---- short jobs and virtual via points ---------------------------------------------------------

// The search gives a short job exactly the virtual via points its method is missing (the
// default path for such jobs, the S-curve construction, is tested in point_to_point_test).
TEST(Planner, TwoAndThreePointJobsForEveryMethod) {
  for (Method m : kAllMethods) {
    for (int points : {2, 3}) {
      PlanRequest r;
      r.method = m;
      r.options.point_to_point = false;
      r.via_points.resize(points, 3);
      if (points == 2) {
        r.via_points << 0, 0, 0, 300, 200, 100;
      } else {
        r.via_points << 0, 0, 0, 150, 50, 20, 300, 200, 100;
      }
      r.limits = table2();
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok()) << to_string(m) << " " << points << ": " << p.error().message;
      const Plan& plan = p.value();
      const int expected = std::max(0, min_via_points(m) - points);
      EXPECT_EQ(plan.virtual_points, expected) << to_string(m) << " " << points;
      EXPECT_EQ(static_cast<int>(plan.virtual_rows.size()), expected);
      EXPECT_EQ(plan.via_points.rows(), points + expected);
      EXPECT_EQ(plan.trajectory.segments(), points + expected - 1);
      EXPECT_TRUE(within_limits(plan.trajectory, r.limits, 1e-9));
      expect_passes_via_points(r, plan);
      // Starts and ends at rest.
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(plan.trajectory.state(a, 0.0).v, 0.0, 1e-9);
        EXPECT_NEAR(plan.trajectory.state(a, plan.metrics.duration).v, 0.0, 1e-9);
        EXPECT_NEAR(plan.trajectory.state(a, plan.metrics.duration).a, 0.0, 1e-7);
      }
    }
  }
}

TEST(Planner, ExtraVirtualPointsOnRequest) {
  PlanRequest r = point_to_point(Method::k5455, 300, 200, 100);
  r.options.point_to_point = false;  // asking for extra points implies the search anyway
  const auto base = plan_time_optimal(r);
  r.options.extra_virtual_points = 3;
  const auto more = plan_time_optimal(r);
  ASSERT_TRUE(base.is_ok() && more.is_ok());
  EXPECT_EQ(base.value().virtual_points, 2);
  EXPECT_EQ(more.value().virtual_points, 5);
  EXPECT_EQ(more.value().virtual_rows, (std::vector<int>{1, 2, 3, 4, 5}));
  EXPECT_TRUE(within_limits(more.value().trajectory, r.limits, 1e-9));
}

// Rest-to-rest point-to-point moves planned by the search against the time-optimal
// jerk-discontinuous durations of PEERS.md: a continuous-jerk plan can never be faster, and
// 5455 with its minimum two virtual via points is within 12 % (the default path, the S-curve
// construction, is tested in point_to_point_test).
TEST(Planner, PointToPointAgainstJerkDiscontinuousOptimum) {
  const double moves[4][4] = {{300, 200, 100, 1.945706},
                              {50, 0, 0, 0.873580},
                              {500, 0, 0, 2.834595},
                              {100, 100, 100, 1.100642}};
  for (const auto& mv : moves) {
    for (Method m : kAllMethods) {
      PlanRequest r = point_to_point(m, mv[0], mv[1], mv[2]);
      r.options.point_to_point = false;
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok()) << p.error().message;
      EXPECT_GE(p.value().metrics.duration, mv[3] * (1 - 1e-6)) << to_string(m);
      if (m == Method::k5455) {
        EXPECT_LE(p.value().metrics.duration, 1.12 * mv[3]);
      }
    }
  }
}

// The goal of the issue: jerk-continuous (5455) point-to-point moves within 1.06x of the
// jerk-discontinuous optimum; reached with 7 virtual via points (2 needed + 5 extra).
TEST(Planner, PointToPoint5455WithSevenVirtualPointsWithin106) {
  const double moves[4][4] = {{300, 200, 100, 1.945706},
                              {50, 0, 0, 0.873580},
                              {500, 0, 0, 2.834595},
                              {100, 100, 100, 1.100642}};
  for (const auto& mv : moves) {
    PlanRequest r = point_to_point(Method::k5455, mv[0], mv[1], mv[2]);
    r.options.extra_virtual_points = 5;
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    EXPECT_EQ(p.value().virtual_points, 7);
    EXPECT_LE(p.value().metrics.duration, 1.06 * mv[3]) << mv[0] << "," << mv[1] << "," << mv[2];
    EXPECT_TRUE(within_limits(p.value().trajectory, r.limits, 1e-9));
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(p.value().trajectory.state(a, 0).j, 0.0, 1e-6);
      EXPECT_NEAR(p.value().trajectory.state(a, p.value().metrics.duration).j, 0.0, 1e-6);
    }
  }
}

// Long jobs skip SLSQP; the smoothed L-BFGS search that replaces it must help a lot where
// equalisation cannot (5455), beat the coordinate descent it replaced at the same budget,
// and give a plan as sound as any other.
TEST(Planner, LongJobsSmoothedSearch) {
  RandomJob gen(99);
  for (Method m : {Method::k434, Method::k5455}) {
    PlanRequest r = gen.make(m, 3, 120);
    r.limits = table2();
    r.options.windowing = PlanOptions::Windowing::kOff;  // the global interpolation's search
    PlanRequest off = r;
    off.options.max_large_job_evaluations = 0;
    planning::SearchVariants descent;
    descent.long_job_search = &bench::coordinate_descent;
    const auto with = plan_time_optimal(r), without = plan_time_optimal(off),
               old = bench::plan_with(r, descent);
    ASSERT_TRUE(with.is_ok() && without.is_ok() && old.is_ok());
    const double t = with.value().metrics.duration;
    // 434's equalisation already ends near where single steps help; 5455's does not.
    if (m == Method::k5455) {
      EXPECT_LT(t, 0.5 * without.value().metrics.duration);
      EXPECT_LT(t, 0.7 * old.value().metrics.duration);
    } else {
      EXPECT_LE(t, without.value().metrics.duration);
      EXPECT_LE(t, old.value().metrics.duration);
    }
    EXPECT_TRUE(within_limits(with.value().trajectory, r.limits, 1e-9));
    EXPECT_NEAR(tightness(with.value().trajectory, r.limits), 1.0, 1e-9);
    EXPECT_LE(with.value().evaluations - without.value().evaluations,
              r.options.max_large_job_evaluations + 1);
  }
}

// ---- boundary states ---------------------------------------------------------------------

TEST(Planner, ImposesBoundaryStates) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.start.velocity = {30, 0, 50};
  r.start.acceleration = {0, 100, 0};
  r.start.jerk = {0, 0, 200};
  r.end.velocity = {0, -20, 0};
  r.end.acceleration = {-100, 0, 0};
  r.end.jerk = {0, 300, 0};
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  const Trajectory& tr = p.value().trajectory;
  const double T = tr.duration();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(tr.state(a, 0).v, r.start.velocity[a], 1e-8);
    EXPECT_NEAR(tr.state(a, 0).a, r.start.acceleration[a], 1e-7);
    EXPECT_NEAR(tr.state(a, 0).j, r.start.jerk[a], 1e-6);
    EXPECT_NEAR(tr.state(a, T).v, r.end.velocity[a], 1e-8);
    EXPECT_NEAR(tr.state(a, T).a, r.end.acceleration[a], 1e-7);
    EXPECT_NEAR(tr.state(a, T).j, r.end.jerk[a], 1e-6);
  }
  EXPECT_TRUE(within_limits(tr, r.limits, 1e-9));
  // Not a time scaling any more, but still tight: some peak sits on its limit.
  EXPECT_GT(tightness(tr, r.limits), 1.0 - 1e-4);
}

// ---- cyclic jobs -------------------------------------------------------------------------

TEST(Planner, CyclicJerkContinuousAcrossCycles) {
  for (int R : {2, 3, 5}) {
    PlanRequest r = task("square", Method::k5455);
    r.repetitions = R;
    r.cycle_jerk = {800, -500, 0};
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    const Plan& plan = p.value();
    const Trajectory& tr = plan.trajectory;
    const int seg = static_cast<int>(r.via_points.rows()) - 1;
    ASSERT_EQ(plan.cycles, R);
    ASSERT_EQ(tr.segments(), R * seg);
    ASSERT_EQ(static_cast<int>(plan.cycle_first_segment.size()), R);
    EXPECT_TRUE(within_limits(tr, r.limits, 1e-9));
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(tr.state(a, 0).j, 0.0, 1e-6);
      EXPECT_NEAR(tr.state(a, tr.duration()).j, 0.0, 1e-6);
      EXPECT_NEAR(tr.state(a, tr.duration()).p, r.via_points(0, a), 1e-7);
    }
    for (int c = 1; c < R; ++c) {
      const int k = plan.cycle_first_segment[c];
      ASSERT_EQ(k, c * seg);
      const double t = tr.knot(k);
      for (int a = 0; a < 3; ++a) {
        const AxisState left = tr.state_in(k - 1, a, t), right = tr.state_in(k, a, t);
        EXPECT_NEAR(left.p, right.p, 1e-8);
        EXPECT_NEAR(left.v, right.v, 1e-8);
        EXPECT_NEAR(left.a, right.a, 1e-7);
        EXPECT_NEAR(left.j, right.j, 1e-6) << "cycle " << c << " axis " << a;
        EXPECT_NEAR(right.j, r.cycle_jerk[a], 1e-6);
        EXPECT_NEAR(right.v, 0.0, 1e-8);
      }
    }
    // Jerk is continuous at every inner via point too, not only at cycle boundaries.
    for (int k = 1; k < tr.segments(); ++k) {
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(tr.state_in(k - 1, a, tr.knot(k)).j, tr.state_in(k, a, tr.knot(k)).j, 1e-6);
      }
    }
  }
}

TEST(Planner, CyclicWithBoundaryVelocity) {
  PlanRequest r = task("circle", Method::k5455);
  r.repetitions = 3;
  r.cycle_velocity = {0, 120, 0};
  r.cycle_jerk = {-300, 0, 0};
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  const Trajectory& tr = p.value().trajectory;
  const int k = p.value().cycle_first_segment[1];
  EXPECT_NEAR(tr.state_in(k, 1, tr.knot(k)).v, 120.0, 1e-8);
  EXPECT_NEAR(tr.state_in(k - 1, 1, tr.knot(k)).v, 120.0, 1e-8);
  EXPECT_TRUE(within_limits(tr, r.limits, 1e-9));
}

// ---- random sweep ----------------------------------------------------------------------------

int sweep_cases() {
  const char* env = std::getenv("GANTRY_PLANNING_CASES");
  return env != nullptr ? std::max(1, std::atoi(env)) : 2400;
}

void expect_plan_is_sound(const PlanRequest& r, const Plan& plan, int c) {
  ASSERT_TRUE(within_limits(plan.trajectory, r.limits, 1e-9)) << "case " << c;
  ASSERT_TRUE(check_limits(plan.trajectory, r.limits).is_ok()) << "case " << c;
  ASSERT_LE(plan.evaluations, r.options.max_evaluations);
  const double T = plan.trajectory.duration();
  const int points = static_cast<int>(r.via_points.rows());
  for (int a = 0; a < r.via_points.cols(); ++a) {
    const double v0 = r.start.velocity.empty() ? 0.0 : r.start.velocity[a];
    const double v1 = r.end.velocity.empty() ? 0.0 : r.end.velocity[a];
    const double a0 = r.start.acceleration.empty() ? 0.0 : r.start.acceleration[a];
    ASSERT_NEAR(plan.trajectory.state(a, 0).v, v0, 1e-7 * (1 + std::fabs(v0))) << "case " << c;
    ASSERT_NEAR(plan.trajectory.state(a, 0).a, a0, 1e-6 * (1 + std::fabs(a0))) << "case " << c;
    ASSERT_NEAR(plan.trajectory.state(a, T).v, v1, 1e-7 * (1 + std::fabs(v1))) << "case " << c;
    if (!r.start.jerk.empty()) {
      ASSERT_NEAR(plan.trajectory.state(a, 0).j, r.start.jerk[a],
                  1e-5 * (1 + std::fabs(r.start.jerk[a])));
    }
    if (!r.end.jerk.empty()) {
      ASSERT_NEAR(plan.trajectory.state(a, T).j, r.end.jerk[a],
                  1e-5 * (1 + std::fabs(r.end.jerk[a])));
    }
    ASSERT_NEAR(plan.trajectory.state(a, 0).p, r.via_points(0, a), 1e-6) << "case " << c;
    ASSERT_NEAR(plan.trajectory.state(a, T).p, r.via_points(points - 1, a), 1e-6) << "case " << c;
  }
}

// Rest-to-rest jobs: always feasible (the time scaling), so every one must be planned.
TEST(PlannerSweep, RandomRestToRestJobsArePlannedFeasible) {
  RandomJob gen(2024);
  const int cases = sweep_cases() / 2;
  for (int c = 0; c < cases; ++c) {
    const int axes = 1 + static_cast<int>(gen.u01(gen.rng) * 3);
    const int points = 2 + static_cast<int>(gen.u01(gen.rng) * 7);
    const PlanRequest r = gen.make(kAllMethods[c % 4], axes, points);
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << "case " << c << ": " << p.error().message;
    expect_plan_is_sound(r, p.value(), c);
    ASSERT_NEAR(tightness(p.value().trajectory, r.limits), 1.0, 1e-9) << "case " << c;
  }
}

// Jobs with boundary states known to be feasible: a window cut out of a feasible plan, with
// the plan's state at the window's ends imposed. The window itself (same durations) is a
// feasible answer in the method's function space, so the planner must find a plan, and it
// should rarely be slower than the window.
TEST(PlannerSweep, RandomJobsWithFeasibleBoundaryStates) {
  RandomJob gen(77);
  const int cases = sweep_cases() / 4;
  int slower = 0, planned = 0, missed = 0;
  for (int c = 0; c < cases; ++c) {
    const Method m = kAllMethods[c % 4];
    const int axes = 1 + static_cast<int>(gen.u01(gen.rng) * 3);
    const int points = 2 + static_cast<int>(gen.u01(gen.rng) * 5);
    PlanRequest outer = gen.make(m, axes, points + 4);
    // The window must come from the method's own (global) function space.
    outer.options.windowing = PlanOptions::Windowing::kOff;
    const auto w = plan_time_optimal(outer);
    ASSERT_TRUE(w.is_ok()) << w.error().message;
    // 3 % slower than the optimum, so that the window is strictly inside the limits.
    std::vector<double> slower_durations = w.value().durations;
    for (double& t : slower_durations) t *= 1.03;
    Interpolator solver;
    Trajectory wt;
    ASSERT_TRUE(solver.build(m, w.value().via_points, slower_durations, {}, {}, wt).is_ok());
    const int i = 1 + static_cast<int>(gen.u01(gen.rng) * 2);  // window start via point
    const int j = i + points - 1;                              // window end via point
    PlanRequest r = outer;
    r.via_points = outer.via_points.middleRows(i, points);
    r.start = r.end = BoundaryState{};
    for (int a = 0; a < axes; ++a) {
      const AxisState s0 = wt.state_in(i, a, wt.knot(i));
      const AxisState s1 = wt.state_in(j - 1, a, wt.knot(j));
      r.start.velocity.push_back(s0.v);
      r.start.acceleration.push_back(s0.a);
      r.end.velocity.push_back(s1.v);
      r.end.acceleration.push_back(s1.a);
      if (can_impose_start_jerk(m)) r.start.jerk.push_back(s0.j);
      if (can_impose_end_jerk(m)) r.end.jerk.push_back(s1.j);
    }
    const auto p = plan_time_optimal(r);
    if (!p.is_ok()) {
      // Feasible, but the search did not find it (docs/planning.md: boundary values close to
      // what the limits allow leave a narrow feasible set). Counted, and kept rare.
      EXPECT_EQ(p.error().code, ErrorCode::kInfeasible) << p.error().message;
      if (std::getenv("GANTRY_PLANNING_VERBOSE") != nullptr) {
        std::printf("window case %d %s: %s\n", c, to_string(m), p.error().message.c_str());
      }
      ++missed;
      continue;
    }
    expect_plan_is_sound(r, p.value(), c);
    ++planned;
    if (p.value().metrics.duration > (wt.knot(j) - wt.knot(i)) * (1 + 1e-6)) ++slower;
  }
  std::printf("windows: %d planned, %d slower than the window they were cut from, %d missed\n",
              planned, slower, missed);
  EXPECT_LE(slower, planned / 10);
  EXPECT_LE(missed, cases / 50);
}

// Arbitrary boundary states: either a sound plan or a refusal that names the constraint.
TEST(PlannerSweep, RandomBoundaryStatesPlannedOrRefusedWithReason) {
  RandomJob gen(4242);
  const int cases = sweep_cases() / 8;
  int planned = 0, refused = 0;
  for (int c = 0; c < cases; ++c) {
    const Method m = kAllMethods[c % 4];
    const int axes = 1 + static_cast<int>(gen.u01(gen.rng) * 3);
    const int points = 2 + static_cast<int>(gen.u01(gen.rng) * 7);
    PlanRequest r = gen.make(m, axes, points);
    for (BoundaryState* s : {&r.start, &r.end}) {
      for (int a = 0; a < axes; ++a) {
        const AxisLimits& l = r.limits.axes[a];
        s->velocity.push_back(gen.uni(0.3 * l.v_min, 0.3 * l.v_max));
        s->acceleration.push_back(gen.uni(0.1 * l.a_min, 0.1 * l.a_max));
      }
    }
    if (can_impose_start_jerk(m)) {
      for (int a = 0; a < axes; ++a) {
        r.start.jerk.push_back(gen.uni(0.3 * r.limits.axes[a].j_min, 0.3 * r.limits.axes[a].j_max));
      }
    }
    const auto p = plan_time_optimal(r);
    if (!p.is_ok()) {
      if (std::getenv("GANTRY_PLANNING_VERBOSE") != nullptr) {
        std::printf("case %d %s %d points: %s\n", c, to_string(m), points,
                    p.error().message.c_str());
      }
      // The search cannot prove infeasibility; after its budget it says so.
      EXPECT_TRUE(p.error().code == ErrorCode::kInfeasible ||
                  p.error().code == ErrorCode::kBudgetExhausted)
          << p.error().message;
      EXPECT_THAT(p.error().message, HasSubstr("limits"));
      ++refused;
      continue;
    }
    ++planned;
    expect_plan_is_sound(r, p.value(), c);
  }
  std::printf("random boundary states: %d planned, %d refused\n", planned, refused);
  // About a third are planned (103 of 300 in the full run); a floor that small samples meet.
  EXPECT_GT(planned, cases / 5);
}

}  // namespace
}  // namespace gantry
