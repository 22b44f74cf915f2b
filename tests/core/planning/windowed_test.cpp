// Tests of the windowed planning mode (PlanOptions::windowing, docs/planning.md "Windowed
// planning"): random long jobs of every method that windows, with random asymmetric limits, are
// planned feasible (exact extrema, 1e-9), pass their via points, are continuous in p, v, a and j
// at every junction (1e-9 relative), are deterministic and independent of the thread count;
// every window rebuilt on its own is the plan's own; refusals say why.
//
// GANTRY_WINDOWED_CASES sets the number of random jobs (default 24).

#include "planning/windowed.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "contour_jobs.hpp"
#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"
#include "gantry/thread_pool.hpp"
#include "planning/chunked_estimate.hpp"
#include "planning/lookahead_estimate.hpp"
#include "planning/windowed_problem.hpp"
#include "random_limits.hpp"

namespace gantry {
namespace {

using Windowing = PlanOptions::Windowing;

int cases() {
  const char* env = std::getenv("GANTRY_WINDOWED_CASES");
  return env != nullptr ? std::max(1, std::atoi(env)) : 24;
}

// Largest |value| of derivative r of axis a over the trajectory (for relative tolerances).
double largest(const Trajectory& tr, int a, int r) {
  if (r == 0) {
    const ValueRange vr = trajectory_range(tr, a, Derivative::kPosition);
    return std::max({std::fabs(vr.min), std::fabs(vr.max), 1.0});
  }
  const auto ex = extrema(tr);
  const ValueRange& vr = r == 1 ? ex[a].velocity : (r == 2 ? ex[a].acceleration : ex[a].jerk);
  return std::max({std::fabs(vr.min), std::fabs(vr.max), 1e-12});
}

double derivative(const AxisState& s, int r) {
  return r == 0 ? s.p : (r == 1 ? s.v : (r == 2 ? s.a : s.j));
}

// Limits, via points, continuity at every inner knot (junctions and inside windows), the
// rest ends, and the windows' own rebuild.
void expect_sound(const PlanRequest& r, const Plan& p, const std::string& what) {
  const Trajectory& tr = p.trajectory;
  ASSERT_EQ(std::string(planning_mode(p)), "windowed") << what;
  ASSERT_GE(p.windows, 2) << what;
  ASSERT_EQ(static_cast<int>(p.window_first_segment.size()), p.windows + 1) << what;
  ASSERT_EQ(static_cast<int>(p.window_states.size()), p.windows + 1) << what;
  EXPECT_EQ(p.window_first_segment.back(), tr.segments()) << what;
  // Every peak within its limit (independent of check_limits: the extrema themselves).
  const auto ex = extrema(tr);
  for (int a = 0; a < tr.axes(); ++a) {
    const AxisLimits& l = r.limits.axes[a];
    const ValueRange* q[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
    const double hi[3] = {l.v_max, l.a_max, l.j_max}, lo[3] = {l.v_min, l.a_min, l.j_min};
    for (int d = 0; d < 3; ++d) {
      EXPECT_LE(q[d]->max, hi[d] * (1 + 1e-9)) << what << " axis " << a << " order " << d + 1;
      EXPECT_GE(q[d]->min, lo[d] * (1 + 1e-9)) << what << " axis " << a << " order " << d + 1;
    }
  }
  // Via points, and p, v, a, j continuous at every inner knot, relative to the quantity's
  // largest value on the whole trajectory.
  for (int a = 0; a < tr.axes(); ++a) {
    double scale[4];
    for (int d = 0; d < 4; ++d) scale[d] = largest(tr, a, d);
    for (int k = 0; k <= tr.segments(); ++k) {
      const double t = tr.knot(k);
      if (k < tr.segments()) {
        EXPECT_NEAR(tr.state_in(k, a, t).p, r.via_points(k, a), 1e-9 * scale[0]) << what;
      }
      if (k == 0 || k == tr.segments()) continue;
      const AxisState left = tr.state_in(k - 1, a, t), right = tr.state_in(k, a, t);
      for (int d = 0; d < 4; ++d) {
        EXPECT_NEAR(derivative(left, d), derivative(right, d), 1e-9 * scale[d])
            << what << ": knot " << k << " axis " << a << " order " << d;
      }
    }
    EXPECT_NEAR(tr.state(a, tr.duration()).p, r.via_points(r.via_points.rows() - 1, a),
                1e-9 * scale[0]);
    // At rest, and with zero jerk, at both ends (every window imposes jerk).
    for (double t : {0.0, tr.duration()}) {
      const AxisState s = tr.state(a, t);
      EXPECT_NEAR(s.v, 0.0, 1e-9 * scale[1]) << what;
      EXPECT_NEAR(s.a, 0.0, 1e-9 * scale[2]) << what;
      if (t == 0.0 || r.method == Method::k5455) {
        EXPECT_NEAR(s.j, 0.0, 1e-9 * scale[3]) << what;
      }
    }
  }
  // Every window rebuilt on its own is the plan's (the streaming path), and verified alone.
  Interpolator solver;
  Trajectory window;
  for (int w = 0; w < p.windows; ++w) {
    ASSERT_TRUE(build_window(p, w, solver, window)) << what;
    EXPECT_TRUE(check_limits(window, r.limits, 1e-9)) << what << " window " << w;
    const int b0 = p.window_first_segment[w];
    ASSERT_EQ(window.segments(), p.window_first_segment[w + 1] - b0);
    for (int k = 0; k < window.segments(); ++k) {
      for (int a = 0; a < tr.axes(); ++a) {
        for (int i = 0; i < poly::kCoefficients; ++i) {
          EXPECT_EQ(window.coefficients(k, a)[i], tr.coefficients(b0 + k, a)[i]) << what;
        }
      }
    }
  }
}

struct Generator {
  std::mt19937 rng;
  explicit Generator(unsigned seed) : rng(seed) {}
  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

  PlanRequest make(Method m, int axes, int points) {
    PlanRequest r;
    r.method = m;
    r.via_points.resize(points, axes);
    // A random walk: long contour-like jobs, not only jumps across the workspace.
    for (int a = 0; a < axes; ++a) r.via_points(0, a) = uni(-100, 100);
    for (int i = 1; i < points; ++i) {
      for (int a = 0; a < axes; ++a) r.via_points(i, a) = r.via_points(i - 1, a) + uni(-40, 40);
    }
    r.limits =
        testing::random_asymmetric_limits(axes, [&](double lo, double hi) { return uni(lo, hi); });
    r.options.windowing = Windowing::kOn;
    return r;
  }
};

TEST(Windowed, RandomLongJobsAreFeasibleContinuousAndDeterministic) {
  Generator gen(1207);
  ThreadPool pool(2);
  const int n = cases();
  for (int c = 0; c < n; ++c) {
    const Method m = c % 2 == 0 ? Method::k5455 : Method::k545;
    const int axes = 1 + c % 3;
    const int points = 12 + static_cast<int>(gen.uni(0, 40));
    PlanRequest r = gen.make(m, axes, points);
    r.options.window_segments = 3 + c % 3;
    const std::string what = "case " + std::to_string(c) + " (" + to_string(m) + ", " +
                             std::to_string(points) + " points, " + std::to_string(axes) +
                             " axes, windows of " + std::to_string(r.options.window_segments) + ")";
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << what << ": " << p.error().message;
    expect_sound(r, p.value(), what);
    EXPECT_LE(p.value().evaluations, r.options.max_evaluations) << what;
    // Deterministic, and the same plan (bit for bit) with two threads.
    const auto again = plan_time_optimal(r);
    PlanRequest threaded = r;
    threaded.options.executor = &pool;
    const auto with_pool = plan_time_optimal(threaded);
    ASSERT_TRUE(again.is_ok() && with_pool.is_ok()) << what;
    EXPECT_EQ(again.value().durations, p.value().durations) << what;
    EXPECT_EQ(with_pool.value().durations, p.value().durations) << what;
    EXPECT_EQ(with_pool.value().evaluations, p.value().evaluations) << what;
  }
}

// Planned, sound (expect_sound), within the budget, and the same plan (bit for bit) again and
// with `pool`.
void expect_sound_and_repeatable(const PlanRequest& r, ThreadPool& pool, const std::string& what) {
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << what << ": " << p.error().message;
  expect_sound(r, p.value(), what);
  EXPECT_LE(p.value().evaluations, r.options.max_evaluations) << what;
  PlanRequest threaded = r;
  threaded.options.executor = &pool;
  const auto again = plan_time_optimal(r), with_pool = plan_time_optimal(threaded);
  ASSERT_TRUE(again.is_ok() && with_pool.is_ok()) << what;
  EXPECT_EQ(again.value().durations, p.value().durations) << what;
  EXPECT_EQ(with_pool.value().durations, p.value().durations) << what;
}

// The estimate in chunks (PlanOptions::estimate_chunk_segments): random long jobs of both
// methods, random asymmetric limits, chunks of 16-32 segments (so 3-8 of them): the plan is as
// sound as with the global estimate (feasible, continuous at every junction), deterministic and
// the same with two threads, within the budget.
TEST(Windowed, ChunkedEstimateIsFeasibleContinuousAndDeterministic) {
  Generator gen(2612);
  ThreadPool pool(2);
  const int n = std::max(2, cases() / 6);
  for (int c = 0; c < n; ++c) {
    const Method m = c % 2 == 0 ? Method::k5455 : Method::k545;
    const int axes = 1 + c % 3;
    const int points = 100 + static_cast<int>(gen.uni(0, 60));
    PlanRequest r = gen.make(m, axes, points);
    r.options.window_segments = 3 + c % 3;
    r.options.estimate_chunk_segments = 16 + 8 * (c % 3);
    ASSERT_TRUE(planning::chunks_estimate(points - 1, r.options));
    const std::string what = "case " + std::to_string(c) + " (" + to_string(m) + ", " +
                             std::to_string(points) + " points, chunks of " +
                             std::to_string(r.options.estimate_chunk_segments) + ")";
    expect_sound_and_repeatable(r, pool, what);
  }
}

// The search in chunks (PlanOptions::search_chunk_segments): random long jobs of both methods,
// random asymmetric limits, chunks of 24-40 segments (so 3-7 of them): the plan is feasible,
// continuous at every junction, the chunks' seams included (expect_sound checks every knot),
// deterministic and the same, bit for bit, with the chunks on two threads; and exactly tight
// (scaled once after the chunks).
TEST(Windowed, ChunkedSearchIsFeasibleContinuousAndDeterministic) {
  Generator gen(4096);
  ThreadPool pool(2);
  const int n = std::max(2, cases() / 6);
  for (int c = 0; c < n; ++c) {
    const Method m = c % 2 == 0 ? Method::k5455 : Method::k545;
    const int axes = 1 + c % 3;
    const int points = 120 + static_cast<int>(gen.uni(0, 60));
    PlanRequest r = gen.make(m, axes, points);
    r.options.window_segments = 3 + c % 3;
    r.options.search_chunk_segments = 24 + 8 * (c % 3);
    BoundaryState rest;
    ASSERT_TRUE(planning::searches_in_chunks(points - 1, rest, rest, r.options));
    const std::string what = "case " + std::to_string(c) + " (" + to_string(m) + ", " +
                             std::to_string(points) + " points, search chunks of " +
                             std::to_string(r.options.search_chunk_segments) + ")";
    expect_sound_and_repeatable(r, pool, what);
    auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << what;
    // Tight: the largest (peak / limit)^(1/r) over axes and orders is 1.
    double tight = 0.0;
    const auto ex = extrema(p.value().trajectory);
    for (int a = 0; a < axes; ++a) {
      const AxisLimits& l = r.limits.axes[a];
      const ValueRange* q[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
      const double hi[3] = {l.v_max, l.a_max, l.j_max}, lo[3] = {l.v_min, l.a_min, l.j_min};
      for (int d = 0; d < 3; ++d) {
        const double ratio = std::max(q[d]->max / hi[d], q[d]->min / lo[d]);
        tight = std::max(tight, std::pow(std::max(ratio, 0.0), 1.0 / (d + 1)));
      }
    }
    EXPECT_NEAR(tight, 1.0, 1e-6) << what;
  }
}

// The look-ahead estimate (PlanOptions::lookahead_estimate_segments): random long jobs of both
// methods, random asymmetric limits: the plan from it is as sound as from the 434 plan
// (feasible, continuous at every junction), deterministic and the same with two threads.
TEST(Windowed, LookaheadEstimateIsFeasibleContinuousAndDeterministic) {
  Generator gen(1712);
  ThreadPool pool(2);
  const int n = std::max(2, cases() / 6);
  for (int c = 0; c < n; ++c) {
    const Method m = c % 2 == 0 ? Method::k5455 : Method::k545;
    const int axes = 1 + c % 3;
    const int points = 60 + static_cast<int>(gen.uni(0, 300));
    PlanRequest r = gen.make(m, axes, points);
    r.options.window_segments = 3 + c % 3;
    r.options.lookahead_estimate_segments = 50;
    ASSERT_TRUE(planning::lookahead_estimates(points - 1, r.options));
    const std::string what = "case " + std::to_string(c) + " (" + to_string(m) + ", " +
                             std::to_string(points) + " points, " + std::to_string(axes) +
                             " axes, look-ahead estimate)";
    expect_sound_and_repeatable(r, pool, what);
  }
}

// The chunked 434 fit of the look-ahead estimate: at every window bound, seams included, the
// state of one 434 interpolation of the whole job at the same durations, to 1e-9 of the
// largest value of its order, with chunks of 24 segments and the default overlap; a shorter
// overlap moves the seams measurably (the test can fail).
TEST(Windowed, ChunkedFitStatesAreTheWholeJobsAtEverySeam) {
  Generator gen(908);
  for (int c = 0; c < 4; ++c) {
    const int axes = 1 + c % 3;
    PlanRequest r = gen.make(Method::k5455, axes, 300 + 37 * c);
    const int n = static_cast<int>(r.via_points.rows()) - 1;
    const std::vector<int> bounds = planning::window_bounds(Method::k5455, n, 4);
    const std::vector<double> T = planning::lookahead_durations(r.via_points, r.limits);
    ASSERT_EQ(static_cast<int>(T.size()), n);
    for (double t : T) ASSERT_TRUE(std::isfinite(t) && t > 0.0);
    Interpolator solver;
    Trajectory whole;
    ASSERT_TRUE(solver.build(Method::k434, r.via_points, T, {}, {}, whole));
    long long interpolated = 0;
    const auto chunked = planning::chunked_fit_states(r.via_points, T, {}, {}, bounds, 24,
                                                      planning::kFitOverlap, &interpolated);
    ASSERT_TRUE(chunked.is_ok());
    EXPECT_GT(interpolated, n);  // overlaps: more than one whole-job interpolation
    const auto rough = planning::chunked_fit_states(r.via_points, T, {}, {}, bounds, 24, 2);
    ASSERT_TRUE(rough.is_ok());
    double worst = 0.0, worst_rough = 0.0;
    for (int a = 0; a < axes; ++a) {
      const double scale[3] = {largest(whole, a, 1), largest(whole, a, 2), largest(whole, a, 3)};
      for (std::size_t j = 1; j + 1 < bounds.size(); ++j) {
        const BoundaryState exact = planning::state_at_knot(whole, bounds[j]);
        const BoundaryState& s = chunked.value()[j];
        const BoundaryState& q = rough.value()[j];
        const double e[3] = {exact.velocity[a], exact.acceleration[a], exact.jerk[a]};
        const double got[3] = {s.velocity[a], s.acceleration[a], s.jerk[a]};
        const double got_rough[3] = {q.velocity[a], q.acceleration[a], q.jerk[a]};
        for (int d = 0; d < 3; ++d) {
          worst = std::max(worst, std::fabs(got[d] - e[d]) / scale[d]);
          worst_rough = std::max(worst_rough, std::fabs(got_rough[d] - e[d]) / scale[d]);
        }
      }
    }
    EXPECT_LE(worst, 1e-9) << "case " << c;
    EXPECT_GT(worst_rough, 1e-6) << "case " << c;
  }
}

// The look-ahead durations follow the geometry: a straight line is crossed at the velocity
// limit in its middle, a 90 degree corner is slower than the straight run before it, and a
// repeated via point gets time to turn around in.
TEST(Windowed, LookaheadDurationsFollowTheGeometry) {
  const Limits table2 = Limits::symmetric(2, 225, 2400, 2400);
  Eigen::MatrixXd line(401, 2);
  for (int i = 0; i < line.rows(); ++i) line.row(i) << 2.0 * i, 0.0;  // 2 mm apart
  const std::vector<double> T = planning::lookahead_durations(line, table2);
  EXPECT_NEAR(T[200], 2.0 / 225.0, 1e-12);
  EXPECT_GT(T[0], 5.0 * T[200]);    // from rest
  EXPECT_GT(T[399], 5.0 * T[200]);  // to rest
  Eigen::MatrixXd corner(201, 2);
  for (int i = 0; i <= 100; ++i) corner.row(i) << 2.0 * i, 0.0;
  for (int i = 101; i <= 200; ++i) corner.row(i) << 200.0, 2.0 * (i - 100);
  const std::vector<double> Tc = planning::lookahead_durations(corner, table2);
  EXPECT_GT(Tc[99], 2.0 * Tc[60]);
  EXPECT_GT(Tc[100], 2.0 * Tc[140]);
  Eigen::MatrixXd repeated = line.topRows(21);
  repeated.row(10) = repeated.row(9);
  const std::vector<double> Tr = planning::lookahead_durations(repeated, table2);
  for (double t : Tr) EXPECT_TRUE(std::isfinite(t) && t > 0.0);
}

// A chunk reaches past its core by the stopping distance (S-curve braking from the velocity
// limit), at least kLeastChunkOverlap segments, never past the job's ends.
TEST(Windowed, ChunkOverlapIsTheStoppingDistance) {
  Eigen::MatrixXd line(2001, 1);
  for (int i = 0; i < line.rows(); ++i) line(i, 0) = 0.5 * i;  // 0.5 mm apart
  // v 225, a 2400, j 2400: a = sqrt(v j) = 735 < 2400, so t = 2 sqrt(v / j) and the distance
  // v sqrt(v / j) = 68.9 mm, 138 segments of 0.5 mm.
  const Limits table2 = Limits::symmetric(1, 225, 2400, 2400);
  EXPECT_EQ(planning::chunk_overlap(line, table2, 1000, +1), 138);
  EXPECT_EQ(planning::chunk_overlap(line, table2, 1000, -1), 138);
  EXPECT_EQ(planning::chunk_overlap(line, table2, 1950, +1), 50);  // the job ends first
  EXPECT_EQ(planning::chunk_overlap(line, table2, 0, -1), 0);
  // Slow axes stop within a segment: the least overlap.
  EXPECT_EQ(planning::chunk_overlap(line, Limits::symmetric(1, 1, 2400, 2400), 1000, +1),
            planning::kLeastChunkOverlap);
  // With the acceleration at its limit: v / 2 (v / a + a / j) = 0.5 * 225 * (0.5 + 0.5) mm.
  const Limits soft_a = Limits::symmetric(1, 225, 450, 2400);
  EXPECT_EQ(planning::chunk_overlap(line, soft_a, 1000, +1),
            static_cast<int>(std::ceil(0.5 * 225 * (225.0 / 450 + 450.0 / 2400) / 0.5)));
}

// The contour the issue reports (a spiral), long enough for the smoothed search, with the
// Table 2 limits: windowed beats the global interpolation by far and stays near 434.
TEST(Windowed, SpiralWithinTargetOf434) {
  PlanRequest r;
  r.via_points = bench::spiral(120);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.method = Method::k434;
  const auto p434 = plan_time_optimal(r);
  r.method = Method::k5455;
  r.options.windowing = Windowing::kOff;
  const auto global = plan_time_optimal(r);
  r.options.windowing = Windowing::kOn;
  const auto windowed = plan_time_optimal(r);
  ASSERT_TRUE(p434.is_ok() && global.is_ok() && windowed.is_ok());
  expect_sound(r, windowed.value(), "spiral 120");
  const double t434 = p434.value().metrics.duration;
  EXPECT_LE(windowed.value().metrics.duration, 1.3 * t434);
  EXPECT_LT(windowed.value().metrics.duration, 0.7 * global.value().metrics.duration);
  // kAuto windows a job this long.
  r.options.windowing = Windowing::kAuto;
  const auto automatic = plan_time_optimal(r);
  ASSERT_TRUE(automatic.is_ok());
  EXPECT_EQ(std::string(planning_mode(automatic.value())), "windowed");
  EXPECT_EQ(automatic.value().durations, windowed.value().durations);
}

// Timing only (lay_out = false, the daemon's streaming): the same durations, window bounds and
// junction states as the laid-out plan, no trajectory, the metrics of the windows merged; every
// window rebuilt from it is the laid-out plan's, coefficient for coefficient. kAuto on a short
// job (planned both ways) picks the same way with or without it.
TEST(Windowed, TimingOnlyIsTheLaidOutPlanWithoutItsTrajectory) {
  for (int points : {12, 120}) {
    PlanRequest r;
    r.via_points = bench::spiral(points);
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.method = Method::k5455;
    const auto full = plan_time_optimal(r);
    r.options.lay_out = false;
    const auto lean = plan_time_optimal(r);
    ASSERT_TRUE(full.is_ok() && lean.is_ok());
    const Plan& f = full.value();
    const Plan& l = lean.value();
    EXPECT_EQ(std::string(planning_mode(l)), std::string(planning_mode(f))) << points;
    EXPECT_EQ(l.durations, f.durations);
    EXPECT_EQ(l.window_first_segment, f.window_first_segment);
    EXPECT_EQ(l.evaluations, f.evaluations);
    if (std::string(planning_mode(f)) != "windowed") {
      EXPECT_TRUE(l.laid_out());
      continue;
    }
    EXPECT_FALSE(l.laid_out());
    EXPECT_TRUE(f.laid_out());
    EXPECT_NEAR(l.metrics.duration, f.metrics.duration, 1e-12 * f.metrics.duration);
    EXPECT_NEAR(l.metrics.jerk_integral_total, f.metrics.jerk_integral_total,
                1e-9 * f.metrics.jerk_integral_total);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(l.metrics.peak_velocity[a], f.metrics.peak_velocity[a]);
      EXPECT_EQ(l.metrics.peak_acceleration[a], f.metrics.peak_acceleration[a]);
      EXPECT_EQ(l.metrics.peak_jerk[a], f.metrics.peak_jerk[a]);
    }
    Interpolator solver;
    Trajectory window;
    for (int w = 0; w < l.windows; ++w) {
      ASSERT_TRUE(build_window(l, w, solver, window));
      const int b0 = l.window_first_segment[w];
      for (int k = 0; k < window.segments(); ++k) {
        for (int a = 0; a < 3; ++a) {
          for (int i = 0; i < poly::kCoefficients; ++i) {
            ASSERT_EQ(window.coefficients(k, a)[i], f.trajectory.coefficients(b0 + k, a)[i]);
          }
        }
      }
    }
  }
}

// kAuto on a short job keeps the faster of the two plans; kOff is the paper's interpolation.
TEST(Windowed, AutoKeepsTheFasterPlanOfShortJobs) {
  for (int points : {8, 12, 17}) {
    PlanRequest r;
    r.via_points = bench::rounded_rectangle(points);
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.method = Method::k5455;
    r.options.windowing = Windowing::kOff;
    const auto global = plan_time_optimal(r);
    r.options.windowing = Windowing::kOn;
    const auto windowed = plan_time_optimal(r);
    r.options.windowing = Windowing::kAuto;
    const auto automatic = plan_time_optimal(r);
    ASSERT_TRUE(global.is_ok() && windowed.is_ok() && automatic.is_ok()) << points;
    EXPECT_EQ(std::string(planning_mode(global.value())), "global");
    EXPECT_EQ(global.value().windows, 1);
    EXPECT_TRUE(global.value().window_first_segment.empty());
    const double best =
        std::min(global.value().metrics.duration, windowed.value().metrics.duration);
    EXPECT_DOUBLE_EQ(automatic.value().metrics.duration, best) << points;
    EXPECT_LE(automatic.value().evaluations, r.options.max_evaluations);
  }
}

// A budget of the windowed search (PlanOptions::max_windowed_refine_evaluations) stops it early:
// the plan is sound (every peak within its limit, continuous, the windows its own), says
// budget_exhausted, costs fewer evaluations, and is never shorter than a larger budget's (the
// search's path is the same up to where it stops, and its best point only improves). Zero means
// no budget of its own; a negative budget is refused.
TEST(Windowed, BudgetOfTheShortJobSearchStopsItFeasible) {
  PlanRequest r;
  r.via_points = bench::rounded_rectangle(12);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.method = Method::k5455;
  r.options.windowing = Windowing::kOn;
  const auto converged = plan_time_optimal(r);
  ASSERT_TRUE(converged.is_ok()) << converged.status().message();
  EXPECT_FALSE(converged.value().budget_exhausted);
  double previous = 0.0;
  for (int budget : {40, 20, 10, 3}) {
    r.options.max_windowed_refine_evaluations = budget;
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << budget << ": " << p.status().message();
    expect_sound(r, p.value(), "budget " + std::to_string(budget));
    EXPECT_TRUE(p.value().budget_exhausted) << budget;
    EXPECT_LT(p.value().evaluations, converged.value().evaluations) << budget;
    EXPECT_GE(p.value().metrics.duration, converged.value().metrics.duration) << budget;
    EXPECT_GE(p.value().metrics.duration, previous) << budget;
    previous = p.value().metrics.duration;
  }
  EXPECT_GT(previous, converged.value().metrics.duration * 1.001);
  r.options.max_windowed_refine_evaluations = -1;
  const auto refused = plan_time_optimal(r);
  ASSERT_FALSE(refused.is_ok());
  EXPECT_EQ(refused.status().code(), ErrorCode::kBadInput);
  EXPECT_NE(refused.status().message().find("max_windowed_refine_evaluations"), std::string::npos)
      << refused.status().message();
}

// Junction states far beyond what the limits allow make every window infeasible: the common
// scale re-chooses them (velocity / lambda, acceleration / lambda^2, jerk / lambda^3 with the
// durations times lambda) and makes the plan exactly tight, never infeasible.
TEST(Windowed, InfeasibleJunctionStatesAreRescaled) {
  const Eigen::MatrixXd via = bench::spiral(25);
  const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
  const std::vector<int> bounds = {0, 4, 8, 12, 16, 20, 24};
  std::vector<BoundaryState> junctions(bounds.size());
  for (BoundaryState& j : junctions) {
    j.velocity = {2000, -1500, 800};  // ten times the limit
    j.acceleration = {30000, 0, -20000};
    j.jerk = {1e5, -1e5, 5e4};
  }
  const std::vector<double> T(24, 0.05);
  planning::WindowedProblem problem;
  ASSERT_TRUE(problem.setup(Method::k5455, via, bounds, {}, {}, limits, T, junctions, nullptr));
  std::vector<double> x = problem.initial_variables();
  ASSERT_TRUE(problem.evaluate(x, nullptr));
  const double lambda = problem.tight_scale();
  EXPECT_GT(lambda, 5.0);
  for (int k = 0; k < problem.segments(); ++k) x[k] += std::log(lambda);
  ASSERT_TRUE(problem.evaluate(x, nullptr));
  EXPECT_NEAR(problem.tight_scale(), 1.0, 1e-12);
  std::vector<double> durations;
  std::vector<BoundaryState> states;
  problem.decode(x, durations, states);
  EXPECT_NEAR(states[1].velocity[0], 2000 / lambda, 1e-9 * 2000);
  EXPECT_NEAR(states[1].jerk[0], 1e5 / (lambda * lambda * lambda), 1e-9 * 1e5);
  // The planner, forced to window the same job, returns a feasible plan.
  PlanRequest r;
  r.via_points = via;
  r.limits = limits;
  r.options.windowing = Windowing::kOn;
  const auto p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  expect_sound(r, p.value(), "spiral 25");
}

// With boundary states the windowed plan is no longer a time scaling; it is planned and sound,
// or refused with a reason, never returned infeasible.
TEST(Windowed, BoundaryStatesPlannedOrRefused) {
  Generator gen(99);
  int planned = 0;
  for (int c = 0; c < 6; ++c) {
    PlanRequest r = gen.make(Method::k5455, 2, 20);
    r.start.velocity = {gen.uni(-20, 20), gen.uni(-20, 20)};
    r.end.acceleration = {gen.uni(-100, 100), 0.0};
    const auto p = plan_time_optimal(r);
    if (!p.is_ok()) {
      EXPECT_TRUE(p.error().code == ErrorCode::kInfeasible ||
                  p.error().code == ErrorCode::kBudgetExhausted)
          << p.error().message;
      EXPECT_FALSE(p.error().message.empty());
      continue;
    }
    EXPECT_TRUE(check_limits(p.value().trajectory, r.limits, 1e-9)) << c;
    const Trajectory& tr = p.value().trajectory;
    for (int a = 0; a < 2; ++a) {
      EXPECT_NEAR(tr.state(a, 0.0).v, r.start.velocity[a], 1e-8);
      EXPECT_NEAR(tr.state(a, tr.duration()).a, r.end.acceleration[a], 1e-7);
    }
    EXPECT_EQ(p.value().windows, 5) << c;  // 19 segments: 4 + 4 + 4 + 4 + 3
    ++planned;
  }
  // Small boundary values on a random walk are usually feasible: most are planned.
  EXPECT_GE(planned, 4);
}

// The pool runs every task exactly once per batch, batch after batch, with the caller taking
// part (under ThreadSanitizer in the sanitizer build).
TEST(ThreadPool, RunsEveryTaskOnce) {
  ThreadPool pool(3);
  EXPECT_EQ(pool.concurrency(), 3);
  std::vector<int> hits(257, 0);
  for (int batch = 0; batch < 200; ++batch) {
    const int count = 1 + batch % 257;
    pool.parallel_for(count, [&](int i) { hits[i] += 1; });
    for (int i = 0; i < count; ++i) ASSERT_EQ(hits[i], 1) << batch << " " << i;
    std::fill(hits.begin(), hits.end(), 0);
  }
  pool.parallel_for(0, [&](int) { FAIL(); });
}

// A 161-point spiral cut into windows of 4 segments, with random junction states drawn from
// `rng` (not at rest, so the windows are coupled through them).
struct SpiralWindows {
  Eigen::MatrixXd via = bench::spiral(161);
  Limits limits = Limits::symmetric(3, 225, 2400, 2400);
  std::vector<int> bounds;
  std::vector<BoundaryState> junctions;
  explicit SpiralWindows(std::mt19937& rng) {
    for (int k = 0; k < 160; k += 4) bounds.push_back(k);
    bounds.push_back(160);
    junctions.resize(bounds.size());
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (BoundaryState& j : junctions) {
      j.velocity = {100 * unit(rng), 100 * unit(rng), 10 * unit(rng)};
      j.acceleration = {500 * unit(rng), 500 * unit(rng), 0.0};
      j.jerk = {1000 * unit(rng), 1000 * unit(rng), 0.0};
    }
  }
};

// A long job's evaluation and gradient on two threads are those of one thread, bit for bit.
TEST(Windowed, ThreadedEvaluationIsTheSame) {
  std::mt19937 rng(5);
  const SpiralWindows job(rng);
  const std::vector<double> T(160, 0.08);
  ThreadPool pool(2);
  std::vector<double> g[2], grad[2];
  for (int t = 0; t < 2; ++t) {
    planning::WindowedProblem p;
    ASSERT_TRUE(p.setup(Method::k5455, job.via, job.bounds, {}, {}, job.limits, T, job.junctions,
                        t == 0 ? nullptr : &pool));
    const std::vector<double> x = p.initial_variables();
    g[t].resize(p.constraints());
    grad[t].resize(p.variables());
    ASSERT_TRUE(p.evaluate(x, g[t].data()));
    std::vector<double> w(p.constraints());
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = std::sin(0.37 * static_cast<double>(i));
    ASSERT_TRUE(p.weighted_gradient(w, grad[t]));
  }
  EXPECT_EQ(g[0], g[1]);
  EXPECT_EQ(grad[0], grad[1]);
}

// The smoothed search's fused evaluation (each window's gradient taken inside its evaluation,
// scaled by its window's factor afterwards) is the smoothed tight scale and the gradient of its
// logarithm, the same as from all constraints at once: log-sum-exp of every g_i + 1, and the
// weighted gradient with the softmax weights / S; and the same, bit for bit, on two threads,
// for every beta of the search. A wrong window factor or a missing window fails it.
TEST(Windowed, FusedSmoothedGradientIsTheSoftmaxWeightedOne) {
  std::mt19937 rng(9);
  const SpiralWindows job(rng);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<double> T(160);
  for (double& t : T) t = 0.08 * (1.0 + 0.3 * unit(rng));
  ThreadPool pool(2);
  for (double beta : {25.0, 100.0, 500.0}) {
    double smoothed[2] = {0.0, 0.0};
    std::vector<double> fused[2];
    for (int t = 0; t < 2; ++t) {
      planning::WindowedProblem p;
      ASSERT_TRUE(p.setup(Method::k5455, job.via, job.bounds, {}, {}, job.limits, T, job.junctions,
                          t == 0 ? nullptr : &pool));
      ASSERT_TRUE(p.fuses_smoothed_gradient());
      const std::vector<double> x = p.initial_variables();
      fused[t].resize(p.variables());
      ASSERT_TRUE(p.evaluate_smoothed(x, beta, smoothed[t], fused[t]));
      const double lambda = p.tight_scale();
      EXPECT_EQ(p.evaluations(), 1);
      if (t == 1) continue;
      // The same quantities from every constraint at once.
      std::vector<double> g(p.constraints());
      ASSERT_TRUE(p.evaluate(x, g.data()));
      EXPECT_EQ(p.tight_scale(), lambda);
      double sum = 0.0;
      std::vector<double> w(g.size());
      for (std::size_t i = 0; i < g.size(); ++i) {
        w[i] = std::exp(beta * (g[i] + 1.0 - lambda));
        sum += w[i];
      }
      const double s = lambda + std::log(sum) / beta;
      EXPECT_NEAR(smoothed[0], s, 1e-12 * s) << beta;
      for (double& wi : w) wi /= sum * s;
      std::vector<double> expected(p.variables());
      ASSERT_TRUE(p.weighted_gradient(w, expected));
      double scale = 0.0;
      for (double e : expected) scale = std::max(scale, std::abs(e));
      ASSERT_GT(scale, 0.0);
      for (std::size_t i = 0; i < expected.size(); ++i) {
        EXPECT_NEAR(fused[0][i], expected[i], 1e-9 * scale)
            << "beta " << beta << ", variable " << i;
      }
    }
    EXPECT_EQ(smoothed[0], smoothed[1]) << beta;
    EXPECT_EQ(fused[0], fused[1]) << beta;
  }
}

TEST(Windowed, RefusalsWhenForced) {
  PlanRequest r;
  r.via_points = bench::spiral(30);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.options.windowing = Windowing::kOn;
  for (Method m : {Method::k434, Method::k445}) {
    r.method = m;
    const auto p = plan_time_optimal(r);
    ASSERT_FALSE(p.is_ok());
    EXPECT_EQ(p.error().code, ErrorCode::kBadInput);
    EXPECT_NE(p.error().message.find("windowed planning needs a method"), std::string::npos)
        << p.error().message;
  }
  r.method = Method::k5455;
  r.via_points = bench::spiral(7);  // 6 segments: no room for two windows of 4
  auto p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBadInput);
  EXPECT_NE(p.error().message.find("room for two windows"), std::string::npos) << p.error().message;
  r.options.window_segments = 2;  // a 5455 window needs 3 segments
  p = plan_time_optimal(r);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.error().code, ErrorCode::kBadInput);
  EXPECT_NE(p.error().message.find("window_segments must be within 3..64"), std::string::npos);
  r.options.window_segments = 3;  // 3 + 3 fit
  p = plan_time_optimal(r);
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  EXPECT_EQ(p.value().windows, 2);
}

}  // namespace
}  // namespace gantry
