// The warped time base of the feed override and hold (motion/feed_rate.hpp): every ramp keeps the
// bound of docs/math.md ("Feed override and hold") on dense samples, for random plans' peaks and
// random changes, changes in the middle of a ramp included; and on a real planned trajectory the
// v, a, j the drive would see (the chain rule on the plan's derivatives) stay within the machine
// limits while the positions stay on the planned path.

#include "gantry/motion/feed_rate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"

namespace gantry::daemon::motion {
namespace {

constexpr double kRel = 1e-9;

// The worst |v|, |a|, |j| of axis i at feed state f (the bound's right-hand sides, which any
// trajectory with these peaks can reach), as fractions of the machine limits: at most 1.
double worst_ratio(const FeedEnvelope& e, const FeedState& f) {
  double worst = 0.0;
  const double r = f.r, dr = std::fabs(f.dr), ddr = std::fabs(f.ddr);
  for (int i = 0; i < e.axes; ++i) {
    if (e.peak_v[i] == 0) continue;
    worst = std::max(worst, e.peak_v[i] * r / e.limit_v[i]);
    worst = std::max(worst, (e.peak_a[i] * r * r + e.peak_v[i] * dr) / e.limit_a[i]);
    worst =
        std::max(worst, (e.peak_j[i] * r * r * r + 3 * e.peak_a[i] * r * dr + e.peak_v[i] * ddr) /
                            e.limit_j[i]);
  }
  return worst;
}

FeedEnvelope random_envelope(std::mt19937& rng, const Limits& machine) {
  std::uniform_real_distribution<double> use(0.05, 1.0);
  std::vector<double> v(3), a(3), j(3);
  for (int i = 0; i < 3; ++i) {
    v[i] = use(rng) * machine.axes[i].v_max;
    a[i] = use(rng) * machine.axes[i].a_max;
    j[i] = use(rng) * machine.axes[i].j_max;
  }
  return feed_envelope(v, a, j, machine);
}

// Samples `p` densely over [0, until] and checks the bound, the rate's range, continuity and
// monotone tau.
void expect_within(const FeedEnvelope& e, const FeedProfile& p, double lo, double hi, double until,
                   const char* what) {
  const int n = 4000;
  FeedState prev = p.at(0.0);
  for (int k = 0; k <= n; ++k) {
    const double t = until * k / n;
    const FeedState f = p.at(t);
    ASSERT_LE(worst_ratio(e, f), 1.0 + kRel) << what << " at t = " << t;
    ASSERT_GE(f.r, lo - 1e-12) << what << " at t = " << t;
    ASSERT_LE(f.r, hi + 1e-12) << what << " at t = " << t;
    ASSERT_GE(f.tau, prev.tau - 1e-15) << what << ": the path backwards at t = " << t;
    // r and r' continuous: the change over one step is bounded by the next derivative.
    const double dt = until / n;
    ASSERT_LE(std::fabs(f.r - prev.r), (std::fabs(prev.dr) + std::fabs(f.dr)) * dt + 1e-12) << what;
    prev = f;
  }
}

TEST(FeedRate, TheSteadyRateAndItsBoundAreThePeaksClosestToTheLimits) {
  const Limits m = Limits::symmetric(3, 200.0, 2000.0, 2000.0);
  // x uses 50 % of v, 80 % of a, 90 % of j; y 70 % of v only.
  const std::vector<double> v = {100.0, 140.0, 0.0}, a = {1600.0, 100.0, 0.0},
                            j = {1800.0, 100.0, 0.0};
  const FeedEnvelope e = feed_envelope(v, a, j, m);
  EXPECT_NEAR(e.steady_rate, std::cbrt(1.0 / 0.9), 1e-12);  // jerk of x: 1.0357
  EXPECT_EQ(e.axis, 0);
  EXPECT_EQ(e.bound, FeedBound::kJerk);
  EXPECT_EQ(e.max_rate, 0.98);   // 0.95 x 1.0357 = 0.9839, in whole percent
  EXPECT_FALSE(e.adjustable());  // 98.4 %: at 100 % no headroom to slow down
  EXPECT_EQ(start_rate(1.0, e.max_rate), 1.0);
  EXPECT_EQ(start_rate(0.5, e.max_rate), 0.5);
  EXPECT_EQ(start_rate(0.99, e.max_rate), 0.98);
  EXPECT_EQ(start_rate(1.2, e.max_rate), 1.0);
  EXPECT_EQ(start_rate(0.5, 0.0), 1.0);  // no headroom known: as planned
  // No ramp can start from rate 1 on it: the jerk of x has no headroom there.
  FeedProfile p;
  EXPECT_FALSE(FeedProfile::change({0.0, 1.0, 0.0, 0.0}, 0.0, e, 0.0, p));
  // A slower plan: the velocity of y sets 150 %.
  const std::vector<double> v2 = {10.0, 100.0, 0.0}, a2 = {10.0, 10.0, 0.0}, j2 = {10.0, 10.0, 0.0};
  const FeedEnvelope e2 = feed_envelope(v2, a2, j2, m);
  EXPECT_NEAR(e2.steady_rate, 1.5 / 0.95, 1e-12);  // capped: 150 % is the most ever asked
  EXPECT_EQ(e2.max_rate, 1.5);
  EXPECT_TRUE(e2.adjustable());
}

TEST(FeedRate, RampsKeepTheBoundAndEndAtTheTargetAtRest) {
  const Limits m = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int ramps = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const FeedEnvelope e = random_envelope(rng, m);
    const double r0 = unit(rng) * e.max_rate, r1 = unit(rng) * e.max_rate;
    FeedProfile p;
    ASSERT_TRUE(FeedProfile::change({2.0, r0, 0.0, 0.0}, r1, e, 0.0, p)) << trial;
    ++ramps;
    EXPECT_NEAR(p.duration(), ramp_time(r0, r1, ramp_bounds(e, std::max(r0, r1))),
                1e-9 * (1 + p.duration()));
    expect_within(e, p, std::min(r0, r1), std::max(r0, r1), p.duration() * 1.2 + 0.01, "ramp");
    const FeedState end = p.at(p.duration());
    EXPECT_EQ(end.r, r1);
    EXPECT_EQ(end.dr, 0.0);
    // Afterwards: the target rate, tau growing at it.
    const FeedState later = p.at(p.duration() + 1.0);
    EXPECT_NEAR(later.tau - end.tau, r1, 1e-12);
  }
  EXPECT_EQ(ramps, 300);
}

TEST(FeedRate, AChangeInTheMiddleOfARampBrakesWithinThatRamp) {
  const Limits m = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  std::mt19937 rng(1414);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const FeedEnvelope e = random_envelope(rng, m);
    const double r0 = unit(rng) * e.max_rate, r1 = unit(rng) * e.max_rate,
                 r2 = unit(rng) * e.max_rate;
    FeedProfile first;
    ASSERT_TRUE(FeedProfile::change({0.0, r0, 0.0, 0.0}, r1, e, 0.0, first));
    const double at = unit(rng) * first.duration();
    const FeedState mid = first.at(at);
    FeedProfile second;
    ASSERT_TRUE(FeedProfile::change(mid, r2, e, first.bound_at(at), second)) << trial;
    // Continuous at the change: the same tau, r and r'.
    const FeedState s0 = second.at(0.0);
    EXPECT_NEAR(s0.tau, mid.tau, 1e-12);
    EXPECT_NEAR(s0.r, mid.r, 1e-12);
    EXPECT_NEAR(s0.dr, mid.dr, 1e-12);
    const double lo = std::min({r0, r1, r2}), hi = std::max({r0, r1, r2});
    expect_within(e, second, lo, hi, second.duration() + 0.01, "changed mid-ramp");
    EXPECT_EQ(second.at(second.duration()).r, r2);
  }
}

// A real plan: every sample of the warped stream keeps the machine limits on p, v, a and j, and
// the positions are the plan's at the warped times; a hold comes to rest within its ramp time.
TEST(FeedRate, AWarpedPlanKeepsTheMachineLimitsAndItsPath) {
  const Limits machine = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
  PlanRequest r;
  r.method = Method::k5455;
  r.limits = Limits::symmetric(3, 150.0, 1500.0, 1200.0);
  r.via_points.resize(5, 3);
  r.via_points << 0, 0, 0, 60, 30, 20, 150, 90, 40, 250, 150, 30, 300, 200, 10;
  auto plan = plan_time_optimal(r);
  ASSERT_TRUE(plan) << plan.error().message;
  const Trajectory& traj = plan.value().trajectory;
  std::vector<double> peak[3];
  for (int d = 0; d < 3; ++d) {
    for (int a = 0; a < 3; ++a) {
      const ValueRange v = trajectory_range(traj, a, static_cast<Derivative>(d + 1));
      peak[d].push_back(std::max(std::fabs(v.min), std::fabs(v.max)));
    }
  }
  const FeedEnvelope e = feed_envelope(peak[0], peak[1], peak[2], machine);
  ASSERT_TRUE(e.adjustable());
  ASSERT_GT(e.max_rate, 1.1);
  // Hold at 0.3 s; 0.3 s after at rest, resume to the highest rate, and 0.3 s later, in the middle
  // of that ramp, change to 80 %.
  const double dt = 0.001;
  FeedProfile p = FeedProfile::constant(0.0, 1.0);
  double origin = 0.0;
  const double targets[] = {0.0, e.max_rate, 0.8};
  double when[] = {0.3, 1e9, 1e9};
  int next = 0;
  double held_at = -1.0, hold_time = 0.0;
  double worst = 0.0;
  bool ended = false;
  for (int i = 0; i < 200000 && !ended; ++i) {
    const double t = i * dt;
    if (next < 3 && t >= when[next]) {
      const FeedState now = p.at(t - origin);
      FeedProfile q;
      ASSERT_TRUE(FeedProfile::change(now, targets[next], e, p.bound_at(t - origin), q));
      if (targets[next] == 0.0) hold_time = q.duration();
      p = q;
      origin = t;
      ++next;
    }
    const FeedState f = p.at(t - origin);
    ended = f.tau >= traj.duration();
    const double tau = std::min(f.tau, traj.duration());
    if (next == 1 && held_at < 0 && f.r == 0.0 && f.dr == 0.0) {
      held_at = t;
      when[1] = t + 0.3;
      when[2] = t + 0.6;
    }
    if (next == 1 && held_at >= 0) {
      // Held: at rest on the path.
      EXPECT_EQ(f.r, 0.0);
      EXPECT_EQ(f.dr, 0.0);
    }
    for (int a = 0; a < 3; ++a) {
      const AxisState s = traj.state(a, tau);
      const double v = s.v * f.r, acc = s.a * f.r * f.r + s.v * f.dr,
                   j = s.j * f.r * f.r * f.r + 3 * s.a * f.r * f.dr + s.v * f.ddr;
      worst =
          std::max({worst, std::fabs(v) / 225.0, std::fabs(acc) / 2400.0, std::fabs(j) / 2400.0});
    }
  }
  EXPECT_TRUE(ended) << "the job never reached its end";
  ASSERT_GE(held_at, 0.0) << "never at rest (plan " << traj.duration() << " s, hold ramp "
                          << hold_time << " s)";
  EXPECT_EQ(next, 3);
  EXPECT_LE(worst, 1.0 + kRel);
  EXPECT_GT(worst, 0.5);  // the check saw real motion
  // At rest within the computed ramp time (the first sample at or after its end).
  EXPECT_LE(held_at - 0.3, hold_time + dt + 1e-9);
  EXPECT_GE(held_at - 0.3, hold_time - 1e-9);
}

}  // namespace
}  // namespace gantry::daemon::motion
