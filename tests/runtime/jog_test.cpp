// The jog generator (motion/jog.hpp): closed-form jerk-limited velocity ramps, a stop that ends
// within its computed time, and soft limits that no sequence of commands gets it across. Every
// state it gives is checked on p, v, a and j (tests/support/setpoint_checks.hpp: each within the
// limits, and the finite differences of the positions the drive would be sent).

#include "gantry/motion/jog.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "../support/setpoint_checks.hpp"

namespace gantry::daemon::motion {
namespace {

constexpr double kDt = 0.001;
constexpr double kA = 2400.0, kJ = 2400.0, kV = 225.0;

JogLimits limits(double lo = -10.0, double hi = 400.0) { return {lo, hi, kV, kA, kJ}; }

Limits machine() { return Limits::symmetric(3, kV, kA, kJ); }

// The generator's states as setpoints of axis x (y and z at rest), for check_setpoints.
struct JogRun {
  std::vector<runtime::SentSetpoint> trace;
  double p_min = 1e300, p_max = -1e300;
  void add(const AxisState& s) {
    runtime::SentSetpoint e;
    e.setpoint.position[0] = s.p;
    e.setpoint.velocity[0] = s.v;
    e.setpoint.acceleration[0] = s.a;
    e.setpoint.jerk[0] = s.j;
    e.followed = {true, true, true};
    trace.push_back(e);
    p_min = std::min(p_min, s.p);
    p_max = std::max(p_max, s.p);
  }
  std::string check() const { return test::check_setpoints(trace, kDt, machine(), 1); }
};

TEST(VelocityRamp, FromRestToAVelocityInClosedForm) {
  const VelocityRamp r = plan_velocity_ramp(5.0, 0.0, 0.0, 100.0, kA, kJ);
  // No plateau: the acceleration peaks at sqrt(J dv) = 489.9 mm/s^2 < A, twice ap / J in all.
  const double ap = std::sqrt(kJ * 100.0);
  EXPECT_NEAR(r.duration(), 2.0 * ap / kJ, 1e-12);
  EXPECT_EQ(r.durations[1], 0.0);
  const AxisState end = r.state(r.duration());
  EXPECT_NEAR(end.v, 100.0, 1e-9);
  EXPECT_EQ(end.a, 0.0);
  // Symmetric S-curve: it covers the mean velocity times its duration.
  EXPECT_NEAR(end.p, 5.0 + 50.0 * r.duration(), 1e-9);
  EXPECT_NEAR(r.state(r.duration() / 2).a, ap, 1e-9);
  // Afterwards, the final velocity.
  EXPECT_NEAR(r.state(r.duration() + 1.0).p, end.p + 100.0, 1e-9);
}

TEST(VelocityRamp, ALongRampHoldsTheAccelerationLimit) {
  const double a_max = 200.0;  // reached after a_max / J = 83 ms
  const VelocityRamp r = plan_velocity_ramp(0.0, -200.0, 0.0, 200.0, a_max, kJ);
  EXPECT_NEAR(r.durations[0], a_max / kJ, 1e-12);
  EXPECT_NEAR(r.durations[1], (400.0 - a_max * a_max / kJ) / a_max, 1e-12);
  EXPECT_NEAR(r.state(r.duration()).v, 200.0, 1e-9);
  EXPECT_NEAR(r.state(1.0).a, a_max, 1e-9);
}

TEST(VelocityRamp, FromAnyStateItEndsAtTheVelocityWithinTheLimits) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> v(-kV, kV), a(-kA, kA);
  for (int i = 0; i < 2000; ++i) {
    const double v0 = v(rng), a0 = a(rng), v1 = v(rng);
    const VelocityRamp r = plan_velocity_ramp(0.0, v0, a0, v1, kA, kJ);
    const AxisState end = r.state(r.duration());
    ASSERT_NEAR(end.v, v1, 1e-8) << v0 << " " << a0 << " " << v1;
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(r.durations[k], 0.0);
      ASSERT_LE(std::abs(r.jerks[k]), kJ);
    }
    for (double t = 0.0; t <= r.duration(); t += r.duration() / 50) {
      ASSERT_LE(std::abs(r.state(t).a), kA * (1 + 1e-12) + 1e-9) << v0 << " " << a0 << " " << v1;
    }
  }
}

TEST(Jog, StartsAndStopsJerkLimitedWithinTheComputedTime) {
  JogGenerator g(limits(), kDt, 0.0);
  JogRun run;
  run.add(g.state());
  g.command(150.0);
  for (int i = 0; i < 500; ++i) run.add(g.next());
  EXPECT_NEAR(g.state().v, 150.0, 1e-9);  // reached and held
  EXPECT_EQ(g.state().a, 0.0);
  const double stop_at = g.stop_position(), stop_time = g.stop_time();
  g.stop();
  g.command(200.0);  // after a stop, nothing restarts it
  int cycles = 0;
  while (!g.at_rest()) {
    run.add(g.next());
    ++cycles;
    ASSERT_LT(cycles, 10000);
  }
  EXPECT_LE(cycles * kDt, stop_time + kDt);
  EXPECT_NEAR(g.state().p, stop_at, 1e-9);
  EXPECT_EQ(g.state().v, 0.0);
  for (int i = 0; i < 20; ++i) run.add(g.next());
  EXPECT_NEAR(g.state().p, stop_at, 1e-9);
  EXPECT_FALSE(g.limited());
  EXPECT_EQ(run.check(), "");
}

TEST(Jog, ZeroVelocityRampsToRestAndANewCommandMovesAgain) {
  JogGenerator g(limits(), kDt, 50.0);
  JogRun run;
  g.command(-100.0);
  for (int i = 0; i < 300; ++i) run.add(g.next());
  g.command(0.0);
  while (!g.at_rest()) run.add(g.next());
  EXPECT_EQ(g.state().v, 0.0);
  g.command(100.0);
  for (int i = 0; i < 500; ++i) run.add(g.next());  // 408 ms to 100 mm/s
  EXPECT_NEAR(g.state().v, 100.0, 1e-9);
  // Turned round mid-ramp: still within the limits.
  g.command(-225.0);
  for (int i = 0; i < 100; ++i) run.add(g.next());
  g.command(225.0);
  for (int i = 0; i < 600; ++i) run.add(g.next());
  EXPECT_EQ(run.check(), "");
}

TEST(Jog, TheSoftLimitIsNeverCrossedAndStopsTheJog) {
  for (double v : {225.0, -225.0, 40.0, -3.0}) {
    JogGenerator g(limits(-10.0, 100.0), kDt, 0.0);
    JogRun run;
    g.command(v);
    for (int i = 0; i < 20000 && !(g.limited() && g.at_rest()); ++i) run.add(g.next());
    ASSERT_TRUE(g.limited()) << v;
    ASSERT_TRUE(g.at_rest()) << v;
    EXPECT_LE(run.p_max, 100.0) << v;
    EXPECT_GE(run.p_min, -10.0) << v;
    // It stops close to the limit: within what one more cycle would have added to the stop.
    const double gap = v > 0 ? 100.0 - g.state().p : g.state().p + 10.0;
    EXPECT_LT(gap, std::abs(v) * kDt * 2 + 1e-6) << v;
    g.command(-v);  // stopped for good: a new jog needs a new generator (a new JOG)
    run.add(g.next());
    EXPECT_EQ(g.state().v, 0.0);
    EXPECT_EQ(run.check(), "") << v;
  }
}

// Random command sequences (GANTRY_JOG_SWEEP of them, default 100): the soft limits hold and
// every state keeps p, v, a, j within the limits.
TEST(Jog, NoSequenceOfCommandsCrossesTheLimits) {
  const char* env = std::getenv("GANTRY_JOG_SWEEP");
  const int cases = env ? std::atoi(env) : 100;
  std::mt19937 rng(1414);
  std::uniform_real_distribution<double> vel(-300.0, 300.0);
  std::uniform_int_distribution<int> hold(1, 400);
  for (int c = 0; c < cases; ++c) {
    JogGenerator g(limits(0.0, 30.0), kDt, 15.0);
    JogRun run;
    for (int k = 0; k < 12 && !g.stopped(); ++k) {
      g.command(k % 4 == 3 ? 0.0 : vel(rng));
      for (int i = hold(rng); i > 0; --i) run.add(g.next());
    }
    g.stop();
    while (!g.at_rest()) run.add(g.next());
    ASSERT_LE(run.p_max, 30.0) << "case " << c;
    ASSERT_GE(run.p_min, 0.0) << "case " << c;
    ASSERT_EQ(run.check(), "") << "case " << c;
  }
}

// A jog by distance: the S-curve averaged over jerk_ramp x its duration, from rest to rest.
JogLimits distance_limits(double jerk_ramp) {
  JogLimits l = limits(-500.0, 500.0);
  l.jerk_ramp = jerk_ramp;
  return l;
}

TEST(JogDistance, EndsExactlyAtTheTargetWithinItsDuration) {
  struct Case {
    double p0, d, v, ramp;
  };
  // Long (cruise at v), short (no cruise, v not reached), tiny, negative, plain S-curve.
  for (const Case c : {Case{0.0, 300.0, 225.0, 0.005}, Case{12.345, -0.75, 100.0, 0.005},
                       Case{-3.0, 0.001, 10.0, 0.005}, Case{100.0, -250.0, 50.0, 0.05},
                       Case{1.0, 42.0, 225.0, 0.0}}) {
    JogGenerator g(distance_limits(c.ramp), kDt, c.p0);
    ASSERT_TRUE(g.move_by(c.d, c.v));
    const RestToRest& m = g.move();
    EXPECT_NEAR(m.duration(), m.curve.duration() * (1.0 + c.ramp), 1e-12);
    JogRun run;
    run.add(g.state());
    int cycles = 0;
    double peak_v = 0.0, step_j = 0.0, last_j = 0.0, last_p = c.p0;
    while (!g.at_rest()) {
      const AxisState s = g.next();
      run.add(s);
      ++cycles;
      ASSERT_LT(cycles, 100000);
      peak_v = std::max(peak_v, std::abs(s.v));
      step_j = std::max(step_j, std::abs(s.j - last_j));
      last_j = s.j;
      // Monotone: the axis never goes back, nor beyond the target.
      ASSERT_GE((s.p - last_p) * c.d, -1e-12) << cycles;
      ASSERT_LE((s.p - (c.p0 + c.d)) * c.d, 1e-12) << cycles;
      last_p = s.p;
    }
    EXPECT_EQ(cycles, static_cast<int>(std::ceil(m.duration() / kDt - 1e-9))) << c.d;
    EXPECT_TRUE(g.reached());
    EXPECT_EQ(g.state().p, c.p0 + c.d) << c.d;  // exactly, not to a tolerance
    EXPECT_EQ(g.state().v, 0.0);
    EXPECT_EQ(g.state().a, 0.0);
    EXPECT_EQ(g.state().j, 0.0);
    EXPECT_LE(peak_v, std::min(c.v, kV) * (1 + 1e-9)) << c.d;
    if (c.ramp > 0.0) {
      // Continuous jerk: from one cycle to the next it changes by at most 2 J / window per s.
      EXPECT_LE(step_j, 2.0 * kJ * kDt / m.window * (1 + 1e-9) + 1e-9) << c.d;
    }
    EXPECT_EQ(run.check(), "") << c.d;
  }
}

TEST(JogDistance, AStopMidMoveEndsShortOfTheTargetWithinItsStopTime) {
  for (int at = 1; at < 1000; at += 37) {
    JogGenerator g(distance_limits(0.005), kDt, 10.0);
    ASSERT_TRUE(g.move_by(-200.0, 225.0));  // about 1.08 s
    JogRun run;
    for (int i = 0; i < at; ++i) run.add(g.next());
    const double stop_at = g.stop_position(), stop_time = g.stop_time();
    g.stop();
    g.command(225.0);  // the dead-man's refresh after the stop: nothing
    int cycles = 0;
    while (!g.at_rest()) {
      run.add(g.next());
      ASSERT_LT(++cycles, 10000);
    }
    EXPECT_FALSE(g.reached());
    EXPECT_LE(cycles * kDt, stop_time + kDt) << at;
    EXPECT_NEAR(g.state().p, stop_at, 1e-9) << at;
    EXPECT_GE(run.p_min, 10.0 - 200.0 - 1e-9) << at;  // never beyond the target
    EXPECT_LE(run.p_max, 10.0) << at;
    EXPECT_EQ(run.check(), "") << at;
  }
}

TEST(JogDistance, ZeroRampsToRestAndTheRefreshChangesNothing) {
  JogGenerator a(distance_limits(0.005), kDt, 0.0), b(distance_limits(0.005), kDt, 0.0);
  ASSERT_TRUE(a.move_by(50.0, 100.0));
  ASSERT_TRUE(b.move_by(50.0, 100.0));
  for (int i = 0; i < 200; ++i) {
    b.command(100.0);  // refreshed every cycle: the same move
    EXPECT_EQ(a.next().p, b.next().p);
  }
  const double stop_at = b.stop_position();
  b.command(0.0);
  EXPECT_FALSE(b.moving());
  JogRun run;
  while (!b.at_rest()) run.add(b.next());
  EXPECT_NEAR(b.state().p, stop_at, 1e-9);
  EXPECT_LT(b.state().p, 50.0);
  EXPECT_FALSE(b.stopped());  // let go, not stopped: no latch in the generator
  EXPECT_EQ(run.check(), "");
}

TEST(JogDistance, RefusedBeyondTheSoftLimitsOrWhenNotAtRest) {
  JogGenerator g(distance_limits(0.005), kDt, 0.0);
  EXPECT_FALSE(g.move_by(500.001, 100.0));
  EXPECT_FALSE(g.move_by(-500.001, 100.0));
  EXPECT_FALSE(g.move_by(0.0, 100.0));
  EXPECT_FALSE(g.move_by(10.0, 0.0));
  EXPECT_TRUE(g.move_by(500.0, 100.0));  // onto the limit is inside
  g.next();
  EXPECT_FALSE(g.move_by(-10.0, 100.0));  // moving already
  JogGenerator h(distance_limits(0.005), kDt, 0.0);
  h.command(50.0);
  h.next();
  EXPECT_FALSE(h.move_by(10.0, 100.0));
}

}  // namespace
}  // namespace gantry::daemon::motion
