// The hold of a plan that uses the machine limits to the full (motion/local_headroom.hpp): on
// random jobs planned with the machine's own limits, a hold at a random moment at 100 % is found
// on almost every job, and every sample the drive would see, from the hold until rest, keeps the
// machine limits on v, a and j and on the first three differences of the positions; the axes come
// to rest on the planned path at the announced time (to the cycle), and the resume from there
// keeps them too. Also: the window ranges are exact against dense sampling.

#include "gantry/motion/local_headroom.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>

#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"

namespace gantry::daemon::motion {
namespace {

const Limits kMachine = Limits::symmetric(3, 225.0, 2400.0, 2400.0);
constexpr double kDt = 0.001;  // the cycle
constexpr double kRel = 1e-9;

int jobs_from_env(int fallback) {
  const char* env = std::getenv("GANTRY_HOLD_JOBS");
  return env ? std::max(1, std::atoi(env)) : fallback;
}

// A random rest-to-rest job (2 to 6 via points, every method but 434) planned with the machine's
// own limits: time-optimal, so at 100 % some quantity is at its limit somewhere.
std::optional<Trajectory> random_plan(std::mt19937& rng) {
  std::uniform_int_distribution<int> points(2, 6), method(1, 3);
  std::uniform_real_distribution<double> pos(-200.0, 200.0);
  PlanRequest r;
  const Method methods[] = {Method::k434, Method::k445, Method::k545, Method::k5455};
  r.method = methods[method(rng)];
  r.limits = kMachine;
  const int n = points(rng);
  r.via_points.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) r.via_points(i, a) = pos(rng);
  }
  auto plan = plan_time_optimal(r);
  if (!plan) return std::nullopt;
  return std::move(plan.value().trajectory);
}

// What the drive sees at real time t of profile p on trajectory traj, every axis.
struct Seen {
  double p[3], v[3], a[3], j[3];
};
Seen seen(const Trajectory& traj, const FeedProfile& prof, double t) {
  const FeedState f = prof.at(t);
  Seen s{};
  const double tau = std::min(f.tau, traj.duration());
  for (int a = 0; a < 3; ++a) {
    const AxisState st = traj.state(a, tau);
    s.p[a] = st.p;
    s.v[a] = st.v * f.r;
    s.a[a] = st.a * f.r * f.r + st.v * f.dr;
    s.j[a] = st.j * f.r * f.r * f.r + 3 * st.a * f.r * f.dr + st.v * f.ddr;
  }
  return s;
}

// Checks every cycle of `prof` over [0, until]: v, a, j within the machine limits and the first
// three differences of the positions within the limits x dt^k (they are integrals of those).
void expect_within_limits(const Trajectory& traj, const FeedProfile& prof, double until,
                          const std::string& what) {
  const int n = static_cast<int>(std::ceil(until / kDt)) + 3;
  double p[4][3] = {};
  for (int i = 0; i <= n; ++i) {
    const Seen s = seen(traj, prof, i * kDt);
    for (int a = 0; a < 3; ++a) {
      const AxisLimits& l = kMachine.axes[a];
      ASSERT_LE(std::fabs(s.v[a]), l.v_max * (1 + kRel))
          << what << " v, axis " << a << ", cycle " << i;
      ASSERT_LE(std::fabs(s.a[a]), l.a_max * (1 + kRel))
          << what << " a, axis " << a << ", cycle " << i;
      ASSERT_LE(std::fabs(s.j[a]), l.j_max * (1 + kRel))
          << what << " j, axis " << a << ", cycle " << i;
      p[0][a] = p[1][a];
      p[1][a] = p[2][a];
      p[2][a] = p[3][a];
      p[3][a] = s.p[a];
      if (i >= 1) {
        ASSERT_LE(std::fabs(p[3][a] - p[2][a]), l.v_max * kDt * (1 + kRel) + 1e-12) << what;
      }
      if (i >= 2) {
        ASSERT_LE(std::fabs(p[3][a] - 2 * p[2][a] + p[1][a]),
                  l.a_max * kDt * kDt * (1 + kRel) + 1e-12)
            << what << " second difference, axis " << a << ", cycle " << i;
      }
      if (i >= 3) {
        ASSERT_LE(std::fabs(p[3][a] - 3 * p[2][a] + 3 * p[1][a] - p[0][a]),
                  l.j_max * kDt * kDt * kDt * (1 + kRel) + 1e-12)
            << what << " third difference, axis " << a << ", cycle " << i;
      }
    }
  }
}

TEST(LocalHeadroom, WindowRangesAreExactAgainstDenseSampling) {
  std::mt19937 rng(7);
  int checked = 0;
  for (int job = 0; job < 20; ++job) {
    const auto traj = random_plan(rng);
    if (!traj) continue;
    std::uniform_real_distribution<double> at(0.0, traj->duration());
    for (int w = 0; w < 10; ++w) {
      double t0 = at(rng), t1 = at(rng);
      if (t1 < t0) std::swap(t0, t1);
      const WindowRanges pk = window_ranges(*traj, t0, t1);
      ASSERT_EQ(pk.axes, 3);
      const int n = 20000;
      for (int a = 0; a < 3; ++a) {
        double v = 0, ac = 0, j = 0, slope_v = 0, slope_a = 0, slope_j = 0;
        double v_lo = 1e300, v_hi = -1e300;
        for (int k = 0; k <= n; ++k) {
          const AxisState s = traj->state(a, t0 + (t1 - t0) * k / n);
          v = std::max(v, std::fabs(s.v));
          v_lo = std::min(v_lo, s.v);
          v_hi = std::max(v_hi, s.v);
          ac = std::max(ac, std::fabs(s.a));
          j = std::max(j, std::fabs(s.j));
          slope_v = std::max(slope_v, std::fabs(s.a));
          slope_a = std::max(slope_a, std::fabs(s.j));
          slope_j = std::max(slope_j, std::fabs(s.s));
        }
        const double h = (t1 - t0) / n;
        // Never below a sample; above the samples by at most the slope over half a step.
        EXPECT_GE(pk.peak(1, a), v * (1 - 1e-9) - 1e-9);
        EXPECT_GE(pk.peak(2, a), ac * (1 - 1e-9) - 1e-9);
        EXPECT_GE(pk.peak(3, a), j * (1 - 1e-9) - 1e-9);
        EXPECT_LE(pk.peak(1, a), v + slope_v * h + 1e-9);
        EXPECT_LE(pk.peak(2, a), ac + slope_a * h + 1e-9);
        // Signed: the range holds every sample, and is no wider than they are, to the slope.
        EXPECT_LE(pk.d[0][a].lo, v_lo + 1e-9);
        EXPECT_GE(pk.d[0][a].hi, v_hi - 1e-9);
        EXPECT_GE(pk.d[0][a].lo, v_lo - slope_v * h - 1e-9);
        EXPECT_LE(pk.d[0][a].hi, v_hi + slope_v * h + 1e-9);
        // The jerk of 434 steps at knots (its snap is then unbounded between samples): bound it
        // by the whole trajectory's instead.
        EXPECT_LE(pk.peak(3, a), j + slope_j * h + 1e-6 * kMachine.axes[a].j_max + 1e-9);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 300);
}

// The hold at a random moment of a job planned at the machine limits, and the resume from rest.
TEST(LocalHeadroom, HoldsOfPlansAtTheMachineLimitsKeepThemAndEndAtRestOnThePath) {
  std::mt19937 rng(14);
  const int jobs = jobs_from_env(60);
  int planned = 0, held = 0, at_end = 0, resumed = 0, climbs = 0;
  double worst_wait = 0.0, worst_ramp = 0.0, left_at_end = 0.0, slowest_ms = 0.0;
  int worst_evaluations = 0, worst_candidates = 0;
  HeadroomSearch search;
  for (int job = 0; job < jobs; ++job) {
    const auto traj = random_plan(rng);
    if (!traj) continue;
    ++planned;
    // The plan really is at a limit: its global headroom is below the 5 % reserve.
    std::vector<double> peak[3];
    for (int d = 0; d < 3; ++d) {
      for (int a = 0; a < 3; ++a) {
        const ValueRange v = trajectory_range(*traj, a, static_cast<Derivative>(d + 1));
        peak[d].push_back(std::max(std::fabs(v.min), std::fabs(v.max)));
      }
    }
    const FeedEnvelope global = feed_envelope(peak[0], peak[1], peak[2], kMachine);
    ASSERT_LT(global.max_rate, 1.0) << "job " << job << " has headroom at 100 %";
    // The hold comes at a random cycle in the first 80 % of the job.
    std::uniform_real_distribution<double> when(0.0, 0.8 * traj->duration());
    FeedState from;
    from.tau = std::floor(when(rng) / kDt) * kDt;
    FeedProfile hold;
    const auto t0 = std::chrono::steady_clock::now();
    const LocalRamp r = search.find(*traj, 0.0, traj->duration(), from, 0.0, kMachine, hold);
    // Reported, not asserted (a unit test is no benchmark): the figure the log line gives.
    slowest_ms = std::max(
        slowest_ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    worst_evaluations = std::max(worst_evaluations, r.bins);
    worst_candidates = std::max(worst_candidates, r.candidates);
    const std::string what = "job " + std::to_string(job) + " hold at " + std::to_string(from.tau);
    if (!r.found) {
      // Nowhere between here and the end: the job comes to rest at its own end. That is so only
      // where the stretch to the end never leaves headroom for a ramp to fit before it.
      ++at_end;
      left_at_end = std::max(left_at_end, traj->duration() - from.tau);
      if (std::getenv("GANTRY_HOLD_VERBOSE")) {
        std::printf("%s: at its end, %.3f s of %.3f s left, %d windows\n", what.c_str(),
                    traj->duration() - from.tau, traj->duration(), r.bins);
      }
      continue;
    }
    ++held;
    worst_wait = std::max(worst_wait, r.wait_s);
    worst_ramp = std::max(worst_ramp, r.ramp_s);
    ASSERT_GE(r.tau0, from.tau) << what;
    ASSERT_LE(r.tau1, traj->duration() + 1e-12) << what;
    // Until the ramp starts the job runs as planned.
    const FeedState in_wait = hold.at(r.wait_s * 0.5);
    EXPECT_EQ(in_wait.r, 1.0) << what;
    EXPECT_NEAR(in_wait.tau, from.tau + r.wait_s * 0.5, 1e-12) << what;
    const double rest_at = r.wait_s + r.ramp_s;
    ASSERT_NO_FATAL_FAILURE(expect_within_limits(*traj, hold, rest_at + 0.05, what));
    // At rest on the path at the announced time, to the cycle: the first cycle at or after it is
    // at rate 0 and the one before is not.
    const int rest_cycle = static_cast<int>(std::ceil(rest_at / kDt));
    const FeedState at_rest = hold.at(rest_cycle * kDt);
    EXPECT_EQ(at_rest.r, 0.0) << what;
    EXPECT_EQ(at_rest.dr, 0.0) << what;
    EXPECT_NEAR(at_rest.tau, r.tau1, 1e-9) << what;
    if (rest_cycle >= 1 && (rest_cycle - 1) * kDt < rest_at - 1e-12) {
      EXPECT_GT(hold.at((rest_cycle - 1) * kDt).r, 0.0) << what;
    }
    const Seen still = seen(*traj, hold, rest_cycle * kDt + 0.5);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(still.v[a], 0.0) << what;
      EXPECT_NEAR(still.p[a], traj->state(a, r.tau1).p, 1e-12) << what;
    }
    // Resume from rest: to 100 % where the stretch ahead allows at once, else (the streamer's
    // way) first to the plan's highest rate on its global headroom, then on to 100 % where the
    // path ahead leaves headroom.
    FeedState rest = at_rest;
    FeedProfile up;
    const LocalRamp back = search.find(*traj, 0.0, traj->duration(), rest, 1.0, kMachine, up);
    if (back.found) {
      ++resumed;
      ASSERT_NO_FATAL_FAILURE(
          expect_within_limits(*traj, up, back.ramp_s + 0.05, what + " resume"));
      EXPECT_EQ(up.at(back.ramp_s + 1e-9).r, 1.0) << what;
    } else {
      ++climbs;
      ASSERT_GT(global.max_rate, 0.0);
      FeedProfile first;
      ASSERT_TRUE(FeedProfile::change(rest, global.max_rate, global, 0.0, first))
          << what << ": max rate " << global.max_rate << ", rest r " << rest.r << " dr " << rest.dr;
      ASSERT_NO_FATAL_FAILURE(
          expect_within_limits(*traj, first, first.duration() + 0.05, what + " resume"));
    }
  }
  std::printf(
      "%d jobs planned: %d held on the path, %d at their end; resumed to 100 %% at once "
      "%d, by a climb %d; longest wait %.3f s, ramp %.3f s; most bins %d, starts %d; held at "
      "the end with at most %.3f s left; slowest search %.2f ms\n",
      planned, held, at_end, resumed, climbs, worst_wait, worst_ramp, worst_evaluations,
      worst_candidates, left_at_end, slowest_ms);
  EXPECT_GT(planned, jobs / 2);
  // A hold on the path is the rule, the job's end the exception.
  EXPECT_GE(held, planned * 2 / 3);
}

// A plan with headroom everywhere: the hold starts at once (no wait), like the global one.
TEST(LocalHeadroom, APlanWithHeadroomIsHeldAtOnce) {
  PlanRequest r;
  r.method = Method::k5455;
  r.limits = Limits::symmetric(3, 150.0, 1500.0, 1200.0);
  r.via_points.resize(4, 3);
  r.via_points << 0, 0, 0, 60, 30, 20, 150, 90, 40, 250, 150, 30;
  auto plan = plan_time_optimal(r);
  ASSERT_TRUE(plan) << plan.error().message;
  const Trajectory& traj = plan.value().trajectory;
  FeedState from;
  from.tau = 0.3;
  FeedProfile hold;
  HeadroomSearch search;
  const LocalRamp found = search.find(traj, 0.0, traj.duration(), from, 0.0, kMachine, hold);
  ASSERT_TRUE(found.found);
  EXPECT_EQ(found.wait_s, 0.0);
  EXPECT_EQ(found.tau0, 0.3);
  ASSERT_NO_FATAL_FAILURE(expect_within_limits(traj, hold, found.ramp_s + 0.05, "hold"));
}

}  // namespace
}  // namespace gantry::daemon::motion
