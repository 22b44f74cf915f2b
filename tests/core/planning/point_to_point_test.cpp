// Tests of the point-to-point construction (core/include/gantry/point_to_point.hpp), the
// default planner of rest-to-rest moves of 2 and 3 via points.
//
// GANTRY_P2P_CASES sets the number of random moves of the sweep per method (default 300).

#include "gantry/point_to_point.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "gantry/extrema.hpp"
#include "gantry/s_curve.hpp"
#include "peers_moves.hpp"
#include "random_limits.hpp"

namespace gantry {
namespace {

using ::testing::HasSubstr;

int sweep_cases() {
  const char* env = std::getenv("GANTRY_P2P_CASES");
  return env != nullptr ? std::max(1, std::atoi(env)) : 300;
}

double optimum_of(const PlanRequest& r) {
  const Eigen::RowVectorXd from = r.via_points.row(0),
                           to = r.via_points.row(r.via_points.rows() - 1);
  return jerk_limited_optimum({from.data(), static_cast<std::size_t>(from.size())},
                              {to.data(), static_cast<std::size_t>(to.size())}, r.limits);
}

struct Random : testing::RandomLimits {
  using RandomLimits::RandomLimits;
  // A move of 1-3 axes, each displaced by a micrometre to a metre (or not at all).
  PlanRequest move(Method m) {
    PlanRequest r;
    r.method = m;
    const int axes = 1 + static_cast<int>(uni(0, 3));
    r.via_points.resize(2, axes);
    for (int a = 0; a < axes; ++a) {
      r.via_points(0, a) = uni(-500, 500);
      const double d = uni(0, 1) < 0.15 ? 0.0 : (uni(0, 1) < 0.5 ? -1 : 1) * logu(1e-3, 1e3);
      r.via_points(1, a) = r.via_points(0, a) + d;
      r.limits.axes.push_back(limits());
    }
    if (r.via_points.row(0) == r.via_points.row(1)) r.via_points(1, 0) += 1.0;
    return r;
  }
};

// p, v, a (and j where the method keeps it continuous) agree on both sides of every knot, the
// plan starts and ends at rest (and with zero jerk where the method imposes it), at exactly the
// requested points.
void expect_smooth_and_exact(const PlanRequest& r, const Plan& p, int c) {
  const Trajectory& tr = p.trajectory;
  const int last = static_cast<int>(r.via_points.rows()) - 1;
  ASSERT_EQ(p.via_points.row(0), r.via_points.row(0)) << c;
  ASSERT_EQ(p.via_points.row(p.via_points.rows() - 1), r.via_points.row(last)) << c;
  for (int a = 0; a < tr.axes(); ++a) {
    const AxisLimits& l = r.limits.axes[a];
    const double vs = std::max(l.v_max, -l.v_min), as = std::max(l.a_max, -l.a_min),
                 js = std::max(l.j_max, -l.j_min);
    const double ps = std::max(1.0, std::fabs(r.via_points(last, a)));
    const AxisState s0 = tr.state(a, 0.0), s1 = tr.state(a, tr.duration());
    ASSERT_NEAR(s0.p, r.via_points(0, a), 1e-12 * ps) << c;
    ASSERT_NEAR(s1.p, r.via_points(last, a), 1e-12 * ps) << c;
    ASSERT_NEAR(s0.v, 0.0, 1e-9 * vs) << c;
    ASSERT_NEAR(s1.v, 0.0, 1e-9 * vs) << c;
    ASSERT_NEAR(s0.a, 0.0, 1e-9 * as) << c;
    ASSERT_NEAR(s1.a, 0.0, 1e-9 * as) << c;
    if (can_impose_start_jerk(r.method)) {
      ASSERT_NEAR(s0.j, 0.0, 1e-9 * js) << c;
    }
    if (can_impose_end_jerk(r.method)) {
      ASSERT_NEAR(s1.j, 0.0, 1e-9 * js) << c;
    }
    for (int k = 1; k < tr.segments(); ++k) {
      const AxisState left = tr.state_in(k - 1, a, tr.knot(k));
      const AxisState right = tr.state_in(k, a, tr.knot(k));
      ASSERT_NEAR(left.p, right.p, 1e-9 * ps) << c << " knot " << k;
      ASSERT_NEAR(left.v, right.v, 1e-9 * vs) << c << " knot " << k;
      ASSERT_NEAR(left.a, right.a, 1e-9 * as) << c << " knot " << k;
      if (jerk_continuous(r.method)) {
        ASSERT_NEAR(left.j, right.j, 1e-7 * js) << c << " knot " << k;
      }
    }
  }
}

// The plan is the method's own interpolation through its via points with its durations.
void expect_is_the_interpolation(const Plan& p, int c) {
  Interpolator solver;
  Trajectory again;
  ASSERT_TRUE(solver.build(p.method, p.via_points, p.durations, {}, {}, again).is_ok()) << c;
  for (int k = 0; k < p.trajectory.segments(); ++k) {
    for (int a = 0; a < p.trajectory.axes(); ++a) {
      for (double f : {0.0, 0.37, 1.0}) {
        const double t = p.trajectory.knot(k) + f * p.trajectory.segment_duration(k);
        const double scale = std::max(1.0, p.via_points.col(a).cwiseAbs().maxCoeff());
        ASSERT_NEAR(again.state_in(k, a, t).p, p.trajectory.state_in(k, a, t).p, 1e-9 * scale) << c;
      }
    }
  }
}

TEST(PointToPoint, RuckigDurationsTimesOnePlusRamp) {
  for (Method m : kAllMethods) {
    for (const bench::PeersMove& mv : bench::kPeersMoves) {
      PlanRequest r;
      r.method = m;
      r.via_points.resize(2, 3);
      r.via_points << 0, 0, 0, mv.x, mv.y, mv.z;
      r.limits = Limits::symmetric(3, 225, 2400, 2400);
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok()) << p.error().message;
      EXPECT_EQ(p.value().source, PlanSource::kPointToPoint);
      EXPECT_NEAR(p.value().jerk_limited_optimum, mv.ruckig_duration, 1e-6);
      const double ratio = m == Method::k434 ? 1.0 : 1.0 + r.options.jerk_ramp;
      EXPECT_NEAR(p.value().metrics.duration, ratio * mv.ruckig_duration, 2e-6) << to_string(m);
      // Equal limits on every axis: the lead's profile suits all, the path is the chord.
      for (int k = 1; k + 1 < p.value().via_points.rows(); ++k) {
        const Eigen::RowVectorXd q = p.value().via_points.row(k);
        const double s = q[0] / mv.x;
        EXPECT_NEAR(q[1], s * mv.y, 1e-9);
        EXPECT_NEAR(q[2], s * mv.z, 1e-9);
      }
    }
  }
}

// The sweep of the tests: extreme limit ratios, micrometre to metre moves, 1-3 axes,
// asymmetric limits, every method.
TEST(PointToPoint, RandomMovesFeasibleExactSmoothAndWithinOnePlusRamp) {
  Random gen(42);
  const int cases = sweep_cases();
  for (Method m : kAllMethods) {
    for (int c = 0; c < cases; ++c) {
      const PlanRequest r = gen.move(m);
      ASSERT_TRUE(is_point_to_point(r));
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok()) << c << ": " << p.error().message;
      const Plan& plan = p.value();
      ASSERT_EQ(plan.source, PlanSource::kPointToPoint) << c;
      ASSERT_TRUE(check_limits(plan.trajectory, r.limits, 1e-9)) << c;
      const double opt = optimum_of(r);
      ASSERT_NEAR(plan.jerk_limited_optimum, opt, 1e-15 * opt) << c;
      const double ratio = plan.metrics.duration / opt;
      ASSERT_GE(ratio, 1.0 - 1e-9) << c;
      // (The jerk phases of the profiles last at least 1e-6 of the move, which costs up to
      // about 4e-6 of its time at the most extreme ratios.)
      ASSERT_LE(ratio, (m == Method::k434 ? 1.0 : 1.0 + r.options.jerk_ramp) + 1e-5) << c;
      ASSERT_EQ(plan.evaluations, 0) << c;
      ASSERT_EQ(plan.virtual_points, static_cast<int>(plan.via_points.rows()) - 2) << c;
      expect_smooth_and_exact(r, plan, c);
    }
  }
}

// With limits and moves of the workspace's scale (the table of docs/planning.md), the plan is
// the method's own interpolation through its via points with its durations. (With a jerk phase
// of a millisecond next to a cruise of a day the interpolation through positions is too
// ill-conditioned to reproduce it, which is why the plan is built from the profiles directly.)
TEST(PointToPoint, IsTheMethodsInterpolationOfItsViaPoints) {
  std::mt19937 rng(5);
  auto logu = [&](double lo, double hi) {
    return std::exp(std::uniform_real_distribution<double>(std::log(lo), std::log(hi))(rng));
  };
  for (Method m : kAllMethods) {
    for (int c = 0; c < 40; ++c) {
      PlanRequest r;
      r.method = m;
      r.via_points.resize(2, 3);
      r.via_points << logu(1, 600), logu(1, 400), logu(1, 200), logu(1, 600), logu(1, 400),
          logu(1, 200);
      for (int a = 0; a < 3; ++a) {
        r.limits.axes.push_back(AxisLimits{-logu(50, 1000), logu(50, 1000), -logu(500, 2e4),
                                           logu(500, 2e4), -logu(2e3, 2e5), logu(2e3, 2e5)});
      }
      const auto p = plan_time_optimal(r);
      ASSERT_TRUE(p.is_ok());
      expect_is_the_interpolation(p.value(), c);
    }
  }
}

TEST(PointToPoint, NeverSlowerThanTheSearch) {
  Random gen(7);
  for (Method m : kAllMethods) {
    for (int c = 0; c < 6; ++c) {
      PlanRequest r = gen.move(m);
      const auto fast = plan_time_optimal(r);
      const auto search = plan_by_search(r);
      ASSERT_TRUE(fast.is_ok() && search.is_ok());
      EXPECT_EQ(search.value().source, PlanSource::kSearch);
      EXPECT_LE(fast.value().metrics.duration, search.value().metrics.duration * (1 + 1e-9))
          << to_string(m) << " case " << c;
    }
  }
}

TEST(PointToPoint, JerkRampSetsTheRatioAndTheRampWidth) {
  PlanRequest r;
  r.via_points.resize(2, 1);
  r.via_points << 0, 500;
  r.limits = Limits::symmetric(1, 225, 2400, 2400);
  const double opt = 2.834595;
  for (double ramp : {0.001, 0.02, 0.05, 0.25}) {
    r.options.jerk_ramp = ramp;
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok());
    EXPECT_NEAR(p.value().metrics.duration, (1 + ramp) * opt, 2e-6) << ramp;
    // The first jerk phase of this move lasts 0.306 s: a narrower ramp is the first segment
    // and takes the jerk from 0 to the limit, a wider one spreads that phase out.
    const double ramp_s = ramp * p.value().jerk_limited_optimum;
    if (ramp_s < 0.306) {
      EXPECT_NEAR(p.value().durations.front(), ramp_s, 1e-9 * ramp_s) << ramp;
      EXPECT_NEAR(p.value().trajectory.state(0, ramp_s).j, 2400.0, 1e-6 * 2400) << ramp;
    } else {
      EXPECT_LT(p.value().metrics.peak_jerk[0], 2400.0 * 0.5) << ramp;
    }
  }
  for (double bad : {0.0, -0.1, 0.3, std::nan("")}) {
    r.options.jerk_ramp = bad;
    const auto p = plan_time_optimal(r);
    ASSERT_FALSE(p.is_ok());
    EXPECT_EQ(p.error().code, ErrorCode::kBadInput);
    EXPECT_THAT(p.error().message, HasSubstr("jerk_ramp must be within (0, 0.25]"));
  }
}

TEST(PointToPoint, OnlyRestToRestShortJobsTakeThePath) {
  PlanRequest r;
  r.via_points.resize(2, 2);
  r.via_points << 0, 0, 300, 100;
  r.limits = Limits::symmetric(2, 225, 2400, 2400);
  EXPECT_TRUE(is_point_to_point(r));
  PlanRequest off = r;
  off.options.point_to_point = false;
  EXPECT_EQ(plan_time_optimal(off).value().source, PlanSource::kSearch);
  EXPECT_EQ(plan_time_optimal(off).value().jerk_limited_optimum, 0.0);
  PlanRequest moving = r;
  moving.start.velocity = {10, 0};
  EXPECT_FALSE(is_point_to_point(moving));
  PlanRequest extra = r;
  extra.options.extra_virtual_points = 1;
  EXPECT_FALSE(is_point_to_point(extra));
  PlanRequest four = r;
  four.via_points.resize(4, 2);
  four.via_points << 0, 0, 100, 0, 200, 50, 300, 100;
  EXPECT_FALSE(is_point_to_point(four));
  PlanRequest bad = r;
  bad.limits.axes[1].v_max = -1;
  EXPECT_FALSE(is_point_to_point(bad));
  EXPECT_EQ(plan_time_optimal(bad).error().code, ErrorCode::kBadLimits);
  PlanRequest same = r;
  same.via_points.row(1) = same.via_points.row(0);
  EXPECT_FALSE(is_point_to_point(same));
  EXPECT_EQ(plan_time_optimal(same).error().code, ErrorCode::kBadInput);
  // One interpolation is all the construction needs.
  PlanRequest tight = r;
  tight.options.max_evaluations = 1;
  EXPECT_EQ(plan_time_optimal(tight).value().source, PlanSource::kPointToPoint);
}

TEST(PointToPoint, Deterministic) {
  Random gen(9);
  const PlanRequest r = gen.move(Method::k5455);
  const auto a = plan_time_optimal(r), b = plan_time_optimal(r);
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  EXPECT_EQ(a.value().durations, b.value().durations);
  EXPECT_EQ(a.value().via_points, b.value().via_points);
}

// Different axes binding different limits: no scaled copy of one profile serves both, the
// slower axis keeps its own S-curve stretched to the lead's time, and the ratio holds.
TEST(PointToPoint, AxesBindingDifferentLimits) {
  PlanRequest r;
  r.via_points.resize(2, 2);
  r.via_points << 0, 0, 400, 300;
  r.limits.axes = {AxisLimits{-50, 50, -20000, 20000, -200000, 200000},  // x: velocity-bound
                   AxisLimits{-1000, 1000, -500, 500, -2000, 2000}};     // y: jerk-bound
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok());
  const double opt = optimum_of(r);
  EXPECT_NEAR(p.value().metrics.duration / opt, 1.005, 1e-6);
  // Not the chord: y is not x scaled.
  bool off_chord = false;
  for (int k = 1; k + 1 < p.value().via_points.rows(); ++k) {
    off_chord |= std::fabs(p.value().via_points(k, 1) - 0.75 * p.value().via_points(k, 0)) > 1;
  }
  EXPECT_TRUE(off_chord);
  expect_smooth_and_exact(r, p.value(), 0);
}

// The row of the plan's via points that is the job's middle point (the only real inner row).
int middle_row(const Plan& plan) {
  for (int row = 1; row + 1 < plan.via_points.rows(); ++row) {
    if (std::find(plan.virtual_rows.begin(), plan.virtual_rows.end(), row) ==
        plan.virtual_rows.end()) {
      return row;
    }
  }
  return -1;
}

// 3 points with the middle one on the chord: the 2-point move, passing it at a knot.
TEST(PointToPoint, ThreePointsOnTheChord) {
  for (Method m : kAllMethods) {
    PlanRequest r;
    r.method = m;
    r.via_points.resize(3, 3);
    r.via_points << 10, 20, 30, 130, 100, 70, 310, 220, 130;
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    const Plan& plan = p.value();
    EXPECT_EQ(plan.source, PlanSource::kPointToPoint) << to_string(m);
    EXPECT_NEAR(plan.metrics.duration / optimum_of(r), m == Method::k434 ? 1.0 : 1.005, 1e-6);
    // The middle point is a via point of the plan, passed exactly, at a knot.
    const int real = middle_row(plan);
    ASSERT_GT(real, 0);
    EXPECT_EQ(plan.virtual_points, static_cast<int>(plan.via_points.rows()) - 3);
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(plan.trajectory.state_in(real, a, plan.trajectory.knot(real)).p,
                  r.via_points(1, a), 1e-9);
    }
    expect_smooth_and_exact(r, plan, 0);
  }
}

// 3 points off the chord: the faster of the search's plan and two moves with a stop at the
// middle point; never slower than the search.
TEST(PointToPoint, ThreePointsOffTheChord) {
  Random gen(21);
  int stops = 0;
  for (int c = 0; c < 8; ++c) {
    PlanRequest r;
    r.via_points.resize(3, 3);
    for (int i = 0; i < 3; ++i)
      r.via_points.row(i) << gen.uni(0, 600), gen.uni(0, 400), gen.uni(0, 200);
    for (int a = 0; a < 3; ++a) r.limits.axes.push_back(gen.limits());
    const auto p = plan_time_optimal(r);
    const auto search = plan_by_search(r);
    ASSERT_TRUE(p.is_ok() && search.is_ok());
    EXPECT_LE(p.value().metrics.duration, search.value().metrics.duration) << c;
    ASSERT_TRUE(check_limits(p.value().trajectory, r.limits)) << c;
    if (p.value().source == PlanSource::kStopAndGo) {
      ++stops;
      const Plan& plan = p.value();
      const int real = middle_row(plan);
      ASSERT_GT(real, 0);
      for (int a = 0; a < 3; ++a) {
        const AxisLimits& l = r.limits.axes[a];
        const AxisState s = plan.trajectory.state_in(real, a, plan.trajectory.knot(real));
        EXPECT_NEAR(s.p, r.via_points(1, a), 1e-9 * 600) << c;
        EXPECT_NEAR(s.v, 0.0, 1e-9 * std::max(l.v_max, -l.v_min)) << c;
        EXPECT_NEAR(s.a, 0.0, 1e-9 * std::max(l.a_max, -l.a_min)) << c;
        EXPECT_NEAR(s.j, 0.0, 1e-9 * std::max(l.j_max, -l.j_min)) << c;
      }
      expect_smooth_and_exact(r, plan, c);
    } else {
      EXPECT_EQ(p.value().source, PlanSource::kSearch);
    }
  }
  // With random limits and corners, stopping at the middle point often wins (the search has
  // only one virtual via point for 5455).
  EXPECT_GT(stops, 0);
}

}  // namespace
}  // namespace gantry
