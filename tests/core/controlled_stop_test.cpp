// The controlled stop on random states: it ends at rest, stays within the limits (checked with
// core's exact check_limits), starts continuous with the state it stops from, and all axes share
// its duration.

#include "gantry/controlled_stop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"

namespace gantry {
namespace {

void expect_good_stop(const std::vector<AxisMotion>& s, const Limits& limits, const char* what) {
  const ControlledStop stop = plan_controlled_stop(s, limits);
  ASSERT_TRUE(stop.within_limits) << what << ": peak ratio " << stop.peak_ratio << " v " << s[0].v
                                  << " a " << s[0].a;
  ASSERT_GT(stop.duration_s, 0.0);
  const Trajectory t = stop.to_trajectory();
  const Status st = check_limits(t, limits, 1e-6);
  EXPECT_TRUE(st.is_ok()) << what << ": " << st.message();
  EXPECT_NEAR(t.duration(), stop.duration_s, 1e-12);  // one duration for every axis
  for (int a = 0; a < stop.axes; ++a) {
    // Position, velocity and acceleration continuous at every inner knot.
    for (int k = 1; k < t.segments(); ++k) {
      const AxisState l = t.state_in(k - 1, a, t.knot(k)), r = t.state_in(k, a, t.knot(k));
      EXPECT_NEAR(l.p, r.p, 1e-9 * (1.0 + std::fabs(l.p))) << what;
      EXPECT_NEAR(l.v, r.v, 1e-9 * (1.0 + std::fabs(l.v))) << what;
      EXPECT_NEAR(l.a, r.a, 1e-7 * (1.0 + std::fabs(s[a].a))) << what;
    }
    const AxisState begin = t.state(a, 0.0);
    const AxisState end = t.state(a, t.duration());
    const double scale = 1.0 + std::fabs(s[a].p) + std::fabs(s[a].v) + std::fabs(s[a].a);
    EXPECT_NEAR(begin.p, s[a].p, 1e-9 * scale) << what;
    EXPECT_NEAR(begin.v, s[a].v, 1e-9 * scale) << what;
    EXPECT_NEAR(begin.a, s[a].a, 1e-7 * scale) << what;
    EXPECT_NEAR(end.v, 0.0, 1e-9 * scale) << what;
    EXPECT_NEAR(end.a, 0.0, 1e-7 * scale) << what;
    EXPECT_NEAR(stop.state(a, stop.duration_s).p, end.p, 1e-9 * scale);
    EXPECT_EQ(stop.state(a, stop.duration_s + 1.0).v, 0.0);  // at rest after the end
  }
}

TEST(ControlledStop, RandomStatesInsideTheLimits) {
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int tested = 0;
  for (int i = 0; i < 400; ++i) {
    Limits limits;
    std::vector<AxisMotion> s(3);
    for (int a = 0; a < 3; ++a) {
      AxisLimits l;
      l.v_max = 50.0 + 450.0 * (u(rng) + 1.0) / 2.0;
      l.v_min = -l.v_max * (0.6 + 0.4 * (u(rng) + 1.0) / 2.0);  // asymmetric
      l.a_max = 500.0 + 4500.0 * (u(rng) + 1.0) / 2.0;
      l.a_min = -l.a_max * (0.6 + 0.4 * (u(rng) + 1.0) / 2.0);
      l.j_max = 2000.0 + 48000.0 * (u(rng) + 1.0) / 2.0;
      l.j_min = -l.j_max * (0.6 + 0.4 * (u(rng) + 1.0) / 2.0);
      limits.axes.push_back(l);
      // A state a jerk-limited motion can reach and still stop from inside the limits: the
      // velocity the acceleration carries it to (a|a| / 2J further, J the jerk that takes the
      // acceleration away) stays inside.
      s[a].p = 500.0 * u(rng);
      const double j_tight = std::min(l.j_max, -l.j_min);
      const double a_reach = std::min(0.8 * std::min(l.a_max, -l.a_min),
                                      std::sqrt(2.0 * j_tight * 0.7 * std::min(l.v_max, -l.v_min)));
      s[a].a = a_reach * u(rng);
      const double carry = s[a].a * std::fabs(s[a].a) / (2.0 * (s[a].a > 0.0 ? -l.j_min : l.j_max));
      const double v_room_hi = 0.8 * l.v_max - std::max(0.0, carry);
      const double v_room_lo = 0.8 * l.v_min - std::min(0.0, carry);
      s[a].v = v_room_lo + (v_room_hi - v_room_lo) * (u(rng) + 1.0) / 2.0;
      if (s[a].v > 0.8 * l.v_max || s[a].v < 0.8 * l.v_min) s[a].v = 0.0;
    }
    expect_good_stop(s, limits, "random");
    ++tested;
  }
  EXPECT_EQ(tested, 400);
}

TEST(ControlledStop, StatesOfAPlannedMove) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points.resize(5, 3);
  r.via_points << 0, 0, 0, 50, 20, 5, 120, 60, 10, 200, 100, 0, 260, 40, 30;
  r.limits = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  auto plan = plan_time_optimal(r);
  ASSERT_TRUE(plan.is_ok()) << plan.error().message;
  const Trajectory& t = plan.value().trajectory;
  for (int k = 1; k < 50; ++k) {
    const double time = t.duration() * k / 50.0;
    std::vector<AxisMotion> s(3);
    for (int a = 0; a < 3; ++a) {
      const AxisState st = t.state(a, time);
      s[a] = {st.p, st.v, st.a};
    }
    expect_good_stop(s, r.limits, "planned");
  }
}

TEST(ControlledStop, AtRestStaysPut) {
  const std::vector<AxisMotion> s = {{1.0, 0.0, 0.0}, {2.0, 0.0, 0.0}, {3.0, 0.0, 0.0}};
  const ControlledStop stop = plan_controlled_stop(s, Limits::symmetric(3, 1, 1, 1));
  EXPECT_TRUE(stop.within_limits);
  EXPECT_EQ(stop.duration_s, 0.0);
  EXPECT_EQ(stop.end_position(2), 3.0);
}

TEST(ControlledStop, ReportsAStateNoStopCanMeet) {
  // At the velocity limit and still accelerating hard: every jerk-limited stop overshoots.
  const std::vector<AxisMotion> s = {{0.0, 225.0, 2400.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  const ControlledStop stop = plan_controlled_stop(s, Limits::symmetric(3, 225, 2400, 2400));
  EXPECT_FALSE(stop.within_limits);
  EXPECT_GT(stop.peak_ratio, 1.0);
  EXPECT_GT(stop.duration_s, 0.0);  // still a ramp, the least violating one
}

TEST(ControlledStop, KnotsComeOutSortedAndDistinct) {
  // Six axes whose accelerations reach zero at 0.6, 0.1, 0.4, 0.1, 0.3 and 0.5 s (|a| / J): the
  // shared knots are those times ascending, the repeated 0.1 once, then the braking segment.
  const double jerk = 1000.0;
  const double zero_at[] = {0.6, 0.1, 0.4, 0.1, 0.3, 0.5};
  std::vector<AxisMotion> s;
  for (double t : zero_at) s.push_back({0.0, 0.0, t * jerk});
  const ControlledStop stop = plan_controlled_stop(s, Limits::symmetric(6, 1e4, 1e4, jerk));
  const double expected[] = {0.1, 0.3, 0.4, 0.5, 0.6};
  ASSERT_EQ(stop.segments, 6);
  double knot = 0.0;
  for (int k = 0; k < 5; ++k) {
    EXPECT_GT(stop.durations[k], 0.0) << k;
    knot += stop.durations[k];
    EXPECT_NEAR(knot, expected[k], 1e-12) << k;
  }
  EXPECT_GT(stop.durations[5], 0.0);  // the braking segment
  EXPECT_NEAR(stop.duration_s, 0.6 + stop.durations[5], 1e-12);
}

TEST(ControlledStop, FasterLimitsGiveShorterStops) {
  const std::vector<AxisMotion> s = {{0.0, 100.0, 0.0}, {0.0, -50.0, 200.0}, {0.0, 0.0, 0.0}};
  const ControlledStop slow = plan_controlled_stop(s, Limits::symmetric(3, 225, 1000, 2000));
  const ControlledStop fast = plan_controlled_stop(s, Limits::symmetric(3, 225, 4000, 20000));
  ASSERT_TRUE(slow.within_limits && fast.within_limits);
  EXPECT_LT(fast.duration_s, slow.duration_s);
}

}  // namespace
}  // namespace gantry
