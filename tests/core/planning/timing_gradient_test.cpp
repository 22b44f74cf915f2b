// The exact constraint Jacobian of TimingProblem (interpolation sensitivities, see
// Interpolator::sensitivities) against central differences of the constraints themselves, on
// random jobs of every method: rest to rest, with boundary states, and with virtual via points.
// A wrong sign or a missing term in any of the sensitivity right-hand sides shows up here as a
// relative error of order one.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "gantry/interpolation.hpp"
#include "gantry/thread_pool.hpp"
#include "gantry/timing.hpp"
#include "planning/windowed_problem.hpp"

namespace gantry {
namespace {

struct Case {
  Method method;
  int points;
  bool boundary;
  std::vector<int> virtual_rows;
  bool free_boundary = false;  // the boundary values are variables too (the windowed planner)
};

// Central differences of every constraint by every variable, step h.
std::vector<double> numeric_jacobian(TimingModel& p, const std::vector<double>& x, double h) {
  const int m = p.constraints(), nv = p.variables();
  std::vector<double> jac(static_cast<std::size_t>(m) * nv), gp(m), gm(m);
  for (int j = 0; j < nv; ++j) {
    std::vector<double> y = x;
    y[j] = x[j] + h;
    EXPECT_TRUE(p.evaluate(y, gp.data()));
    y[j] = x[j] - h;
    EXPECT_TRUE(p.evaluate(y, gm.data()));
    for (int i = 0; i < m; ++i)
      jac[static_cast<std::size_t>(i) * nv + j] = (gp[i] - gm[i]) / (2 * h);
  }
  return jac;
}

// Entries of the exact Jacobian that disagree with the central differences beyond a tolerance
// scaled by the row's size (see check_case for the tolerance); the first few are reported.
int jacobian_mismatches(const std::vector<double>& jac, const std::vector<double>& num, int m,
                        int nv, double floor, const std::string& what) {
  int bad = 0;
  for (int i = 0; i < m; ++i) {
    double scale = 1e-3;
    for (int j = 0; j < nv; ++j)
      scale = std::max(scale, std::fabs(num[static_cast<std::size_t>(i) * nv + j]));
    for (int j = 0; j < nv; ++j) {
      const double a = jac[static_cast<std::size_t>(i) * nv + j];
      const double b = num[static_cast<std::size_t>(i) * nv + j];
      if (std::fabs(a - b) > 1e-5 * scale + 1e-3 * std::fabs(b) + floor) {
        if (bad < 5) {
          ADD_FAILURE() << what << ": constraint " << i << " (segment " << i / 18 << ", axis "
                        << (i % 18) / 6 << ", order " << (i % 6) / 2 + 1 << ", "
                        << (i % 2 == 0 ? "max" : "min") << ") variable " << j << ": exact " << a
                        << ", central difference " << b;
        }
        ++bad;
      }
    }
  }
  return bad;
}

// The adjoint gradient of a random weighting of the constraints at x is that weighting of the
// rows of the Jacobian `jac` at x.
void expect_adjoint_is_weighted_jacobian(TimingModel& p, const std::vector<double>& x,
                                         const std::vector<double>& jac, std::mt19937& rng,
                                         const std::string& what) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int m = p.constraints(), nv = p.variables();
  std::vector<double> w(m), grad(nv), g(m);
  for (double& wi : w) wi = unit(rng) > 0.3 ? unit(rng) : 0.0;
  ASSERT_TRUE(p.evaluate(x, g.data()));
  ASSERT_TRUE(p.weighted_gradient(w, grad)) << what;
  for (int j = 0; j < nv; ++j) {
    double expect = 0.0, scale = 1e-12;
    for (int i = 0; i < m; ++i) {
      expect += w[i] * jac[static_cast<std::size_t>(i) * nv + j];
      scale += std::fabs(w[i] * jac[static_cast<std::size_t>(i) * nv + j]);
    }
    EXPECT_NEAR(grad[j], expect, 1e-9 * scale) << what << ", adjoint gradient, variable " << j;
  }
}

void check_case(const Case& c, std::mt19937& rng, const std::string& what) {
  std::uniform_real_distribution<double> pos(-200.0, 200.0), dur(0.3, 1.5), unit(-1.0, 1.0);
  Eigen::MatrixXd via(c.points, 3);
  for (int i = 0; i < c.points; ++i) {
    for (int a = 0; a < 3; ++a) via(i, a) = pos(rng);
  }
  std::vector<double> T(c.points - 1);
  for (double& t : T) t = dur(rng);
  BoundaryState start, end;
  if (c.boundary) {
    start.velocity = {20 * unit(rng), 20 * unit(rng), 20 * unit(rng)};
    start.acceleration = {100 * unit(rng), 100 * unit(rng), 100 * unit(rng)};
    end.velocity = {20 * unit(rng), 20 * unit(rng), 20 * unit(rng)};
    end.acceleration = {100 * unit(rng), 100 * unit(rng), 100 * unit(rng)};
    if (can_impose_start_jerk(c.method)) start.jerk = {300 * unit(rng), 0.0, -100.0};
    if (can_impose_end_jerk(c.method)) end.jerk = {-200.0, 300 * unit(rng), 50.0};
  }
  // Limits so that every constraint sits in the root's curved part (ratio above 0.05) or in the
  // linear continuation; both are exercised by the random sizes.
  const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
  TimingProblem p;
  ASSERT_TRUE(p.setup(c.method, via, c.virtual_rows, start, end, limits, T)) << what;
  if (c.free_boundary) p.free_boundary_values();
  std::vector<double> x = p.initial_variables();
  const int boundary_first = p.variables() - p.boundary_variables();
  for (int i = p.segments(); i < boundary_first; ++i) x[i] = 0.05 * unit(rng);
  const int m = p.constraints(), nv = p.variables();
  std::vector<double> g(m), jac(static_cast<std::size_t>(m) * nv);
  ASSERT_TRUE(p.evaluate(x, g.data(), jac.data())) << what;
  const std::vector<double> num = numeric_jacobian(p, x, 1e-6);
  // Rows whose peak sits at a kink (two candidate instants with equal values) have no
  // derivative; with random data that is measure zero, but a peak at tau = 0 and tau = 1 of
  // a zero jerk segment is not, so compare with a tolerance scaled by the row's size and count
  // the rows that disagree: none may. The absolute 1e-7 is the differences' own noise: a peak
  // that is zero in exact arithmetic (v at a rest end) is 1e-13 mm/s of rounding, which moves
  // randomly by 1e-8 over a step of 1e-6; a wrong term is of the order of the entries (0.1-10).
  // The 1e-3 of the entry itself covers a peak that moves between two candidate instants
  // within the step (the differences then mix both sides of the kink).
  // With the boundary values free, a peak at a window end can sit on the kink between the end
  // and an inner candidate; the differences there mix both sides at 1e-7 (still far below a
  // wrong term), so the floor is 1e-6.
  const double floor = c.free_boundary ? 1e-6 : 1e-7;
  EXPECT_EQ(jacobian_mismatches(jac, num, m, nv, floor, what), 0) << what;
  // The adjoint gradient of a random weighting of the constraints is that weighting of the
  // rows of the Jacobian (checked right after the evaluation it refers to).
  expect_adjoint_is_weighted_jacobian(p, x, jac, rng, what);
  // The values computed alongside the Jacobian are those of a plain evaluation.
  std::vector<double> g_plain(m);
  ASSERT_TRUE(p.evaluate(x, g_plain.data()));
  for (int i = 0; i < m; ++i) EXPECT_EQ(g[i], g_plain[i]) << what << " constraint " << i;
}

TEST(TimingGradient, MatchesCentralDifferencesForEveryMethod) {
  std::mt19937 rng(42);
  int cases = 0;
  for (Method method : {Method::k434, Method::k445, Method::k545, Method::k5455}) {
    for (int points : {4, 5, 8}) {
      for (bool boundary : {false, true}) {
        for (int rep = 0; rep < 4; ++rep) {
          const std::string what = std::string(to_string(method)) + ", " + std::to_string(points) +
                                   " points" + (boundary ? ", boundary states" : "") + ", #" +
                                   std::to_string(rep);
          check_case({method, points, boundary, {}}, rng, what);
          check_case({method, points, boundary, {1, points - 2}}, rng, what + ", virtual rows");
          ++cases;
        }
      }
    }
  }
  EXPECT_EQ(cases, 96);
}

// The windowed planner's windows: boundary values as variables, with and without virtual rows.
TEST(TimingGradient, BoundaryValuesAsVariables) {
  std::mt19937 rng(2024);
  for (Method method : {Method::k434, Method::k445, Method::k545, Method::k5455}) {
    for (int points : {4, 5, 6}) {
      for (int rep = 0; rep < 3; ++rep) {
        const std::string what = std::string(to_string(method)) + ", " + std::to_string(points) +
                                 " points, free boundary values, #" + std::to_string(rep);
        check_case({method, points, true, {}, true}, rng, what);
        check_case({method, points, rep == 0, {1}, true}, rng, what + ", virtual row");
      }
    }
  }
}

// Random via points in a 400 mm cube, durations of 0.3-1.5 s and a random state (v, a, j on
// three axes) at each of `bounds` window bounds: the cases of the windowed problem's tests.
struct WindowedCase {
  Eigen::MatrixXd via;
  std::vector<double> T;
  std::vector<BoundaryState> junctions;
};
WindowedCase random_windowed_case(std::mt19937& rng, int points, std::size_t bounds) {
  std::uniform_real_distribution<double> pos(-200.0, 200.0), dur(0.3, 1.5), unit(-1.0, 1.0);
  WindowedCase c{Eigen::MatrixXd(points, 3), std::vector<double>(points - 1),
                 std::vector<BoundaryState>(bounds)};
  for (int i = 0; i < points; ++i) {
    for (int a = 0; a < 3; ++a) c.via(i, a) = pos(rng);
  }
  for (double& t : c.T) t = dur(rng);
  for (BoundaryState& j : c.junctions) {
    j.velocity = {60 * unit(rng), 60 * unit(rng), 60 * unit(rng)};
    j.acceleration = {400 * unit(rng), 400 * unit(rng), 400 * unit(rng)};
    j.jerk = {800 * unit(rng), 800 * unit(rng), 800 * unit(rng)};
  }
  return c;
}

// The windowed problem: every window's Jacobian carried through the junction states (scaled,
// normalised by the durations either side) to the job's variables, and the weighted gradient
// by one adjoint per window; the same with a thread pool (the same numbers, bit for bit).
TEST(TimingGradient, WindowedProblemMatchesCentralDifferences) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  ThreadPool pool(2);
  for (Method method : {Method::k5455, Method::k545}) {
    for (int rep = 0; rep < 6; ++rep) {
      const int points = 11 + rep;
      std::vector<int> bounds = {0, 3, 7, points - 1};
      if (rep % 2 == 1) bounds = {0, 4, points - 1};
      const auto [via, T, junctions] = random_windowed_case(rng, points, bounds.size());
      BoundaryState start, end;
      if (rep >= 3) start.velocity = {10 * unit(rng), 0.0, 5.0};
      const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
      const std::string what =
          std::string(to_string(method)) + " windowed, #" + std::to_string(rep);
      for (Executor* executor : {static_cast<Executor*>(nullptr), static_cast<Executor*>(&pool)}) {
        planning::WindowedProblem p;
        ASSERT_TRUE(p.setup(method, via, bounds, start, end, limits, T, junctions, executor));
        EXPECT_EQ(p.scalable(), rep < 3);
        std::vector<double> x = p.initial_variables();
        for (int k = 0; k < p.segments(); ++k) x[k] += 0.1 * unit(rng);
        const int m = p.constraints(), nv = p.variables();
        std::vector<double> g(m), jac(static_cast<std::size_t>(m) * nv);
        ASSERT_TRUE(p.evaluate(x, g.data(), jac.data())) << what;
        const std::vector<double> num = numeric_jacobian(p, x, 1e-6);
        EXPECT_EQ(jacobian_mismatches(jac, num, m, nv, 1e-6, what), 0) << what;
        expect_adjoint_is_weighted_jacobian(p, x, jac, rng, what);
        // A common shift of the log-durations scales a rest-to-rest job exactly.
        if (p.scalable()) {
          ASSERT_TRUE(p.evaluate(x, nullptr));
          const double lambda = p.tight_scale();
          std::vector<double> y = x;
          for (int k = 0; k < p.segments(); ++k) y[k] += std::log(lambda);
          ASSERT_TRUE(p.evaluate(y, nullptr));
          EXPECT_NEAR(p.tight_scale(), 1.0, 1e-12) << what;
        }
      }
    }
  }
}

// A chunk of the chunked windowed search: its start and end states are seams, fixed but
// following the chunk's pace (WindowedProblem::follow_ends). The chain rule through that factor
// matches central differences, the problem is scalable, and a common shift of the
// log-durations is an exact time scaling of the chunk, its ends included.
TEST(TimingGradient, WindowedChunkWithFollowingEndsMatchesCentralDifferences) {
  std::mt19937 rng(1212);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (Method method : {Method::k5455, Method::k545}) {
    for (int rep = 0; rep < 4; ++rep) {
      const int points = 11 + rep;
      const std::vector<int> bounds = {0, 4, points - 1};
      const auto [via, T, junctions] = random_windowed_case(rng, points, bounds.size());
      BoundaryState start = junctions.front(), end = junctions.back();
      if (method == Method::k545) end.jerk.clear();
      const bool follow_start = rep != 1, follow_end = rep != 2;
      if (!follow_start) start = BoundaryState{};
      if (!follow_end) end = BoundaryState{};
      const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
      const std::string what = std::string(to_string(method)) + " chunk, #" + std::to_string(rep);
      planning::WindowedProblem p;
      ASSERT_TRUE(p.setup(method, via, bounds, start, end, limits, T, junctions, nullptr));
      EXPECT_FALSE(p.scalable()) << what;
      p.follow_ends(follow_start, follow_end);
      EXPECT_TRUE(p.scalable()) << what;
      std::vector<double> x = p.initial_variables();
      // At the setup's durations the ends are the given states.
      std::vector<double> d0;
      std::vector<BoundaryState> s0;
      p.decode(x, d0, s0);
      if (follow_start) {
        for (int a = 0; a < 3; ++a) {
          EXPECT_NEAR(s0.front().jerk[a], start.jerk[a], 1e-12 * std::fabs(start.jerk[a])) << what;
        }
      }
      for (int k = 0; k < p.segments(); ++k) x[k] += 0.1 * unit(rng);
      const int m = p.constraints(), nv = p.variables();
      std::vector<double> g(m), jac(static_cast<std::size_t>(m) * nv);
      ASSERT_TRUE(p.evaluate(x, g.data(), jac.data())) << what;
      const std::vector<double> num = numeric_jacobian(p, x, 1e-6);
      EXPECT_EQ(jacobian_mismatches(jac, num, m, nv, 1e-6, what), 0) << what;
      expect_adjoint_is_weighted_jacobian(p, x, jac, rng, what);
      ASSERT_TRUE(p.evaluate(x, nullptr));
      const double lambda = p.tight_scale();
      std::vector<double> y = x;
      for (int k = 0; k < p.segments(); ++k) y[k] += std::log(lambda);
      ASSERT_TRUE(p.evaluate(y, nullptr));
      EXPECT_NEAR(p.tight_scale(), 1.0, 1e-12) << what;
      // The ends moved as a time scaling: order r by lambda^-r.
      std::vector<double> dx, dy;
      std::vector<BoundaryState> sx, sy;
      p.decode(x, dx, sx);
      p.decode(y, dy, sy);
      if (follow_start) {
        EXPECT_NEAR(sy.front().acceleration[1], sx.front().acceleration[1] / (lambda * lambda),
                    1e-12 * std::fabs(sx.front().acceleration[1]))
            << what;
      }
      if (follow_end) {
        EXPECT_NEAR(sy.back().velocity[2], sx.back().velocity[2] / lambda,
                    1e-12 * std::fabs(sx.back().velocity[2]))
            << what;
      }
    }
  }
}

TEST(TimingGradient, SingleSegmentAndTwoSegmentJobs) {
  std::mt19937 rng(7);
  // 445 interpolates two via points (one segment); 434 / 545 three.
  check_case({Method::k445, 2, false, {}}, rng, "445, 2 points");
  check_case({Method::k445, 2, true, {}}, rng, "445, 2 points, boundary states");
  check_case({Method::k434, 3, true, {1}}, rng, "434, 3 points, virtual middle");
  check_case({Method::k545, 3, true, {1}}, rng, "545, 3 points, virtual middle");
}

// Via points in a 200 mm cube and durations of 0.05-0.6 s, for the tests of long jobs.
struct RandomJob {
  Eigen::MatrixXd via;
  std::vector<double> T;
};
RandomJob random_job(std::mt19937& rng, int segments) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), dur(0.05, 0.6);
  RandomJob job{Eigen::MatrixXd(segments + 1, 3), std::vector<double>(segments)};
  for (int i = 0; i <= segments; ++i) {
    for (int a = 0; a < 3; ++a) job.via(i, a) = 100.0 * unit(rng);
  }
  for (double& t : job.T) t = dur(rng);
  return job;
}

// The per-segment work spread over an executor (TimingProblem::set_executor) changes no bit:
// constraints, segment ratios, tight scale and the weighted gradient of a long random job, with
// every method, against the same problem evaluated serially, at several points.
TEST(TimingGradient, AnExecutorChangesNoBit) {
  std::mt19937 rng(20261217);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  ThreadPool pool(2);
  const int segments = TimingProblem::kParallelFromSegments + 37;
  for (Method method : {Method::k434, Method::k445, Method::k545, Method::k5455}) {
    const auto [via, T] = random_job(rng, segments);
    const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
    TimingProblem serial, parallel;
    ASSERT_TRUE(serial.setup(method, via, {}, {}, {}, limits, T));
    ASSERT_TRUE(parallel.setup(method, via, {}, {}, {}, limits, T));
    parallel.set_executor(&pool);
    const int m = serial.constraints(), nv = serial.variables();
    for (int trial = 0; trial < 3; ++trial) {
      std::vector<double> x = serial.initial_variables();
      for (double& v : x) v += 0.3 * unit(rng);
      std::vector<double> g1(m), g2(m), w(m), grad1(nv), grad2(nv);
      ASSERT_TRUE(serial.evaluate(x, g1.data()));
      ASSERT_TRUE(parallel.evaluate(x, g2.data()));
      EXPECT_EQ(g1, g2) << to_string(method);
      EXPECT_EQ(serial.tight_scale(), parallel.tight_scale()) << to_string(method);
      for (int k = 0; k < segments; ++k) {
        ASSERT_EQ(serial.segment_ratio(k), parallel.segment_ratio(k)) << to_string(method);
      }
      for (double& v : w) v = unit(rng) > 0.0 ? std::exp(3.0 * unit(rng)) : 0.0;
      ASSERT_TRUE(serial.weighted_gradient(w, grad1));
      ASSERT_TRUE(parallel.weighted_gradient(w, grad2));
      EXPECT_EQ(grad1, grad2) << to_string(method);
      // The gradient is not trivially equal: it is not zero.
      double largest = 0.0;
      for (double v : grad1) largest = std::max(largest, std::fabs(v));
      EXPECT_GT(largest, 0.0);
    }
  }
}

// The fused smoothed evaluation keeps no per-constraint buffer; it must give, bit for bit, what
// the smoothed search computed from evaluate()'s constraint values and weighted_gradient() with
// the softmax weights (the plans of long jobs are unchanged by it), serially and on two
// threads, for every beta of the search. A constraint value taken again differently (another
// root, a wrong index) or another order of the sum fails it.
TEST(TimingGradient, FusedSmoothedEvaluationIsTheBufferedOneBitForBit) {
  std::mt19937 rng(20261218);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  ThreadPool pool(2);
  const int segments = TimingProblem::kParallelFromSegments + 29;
  for (Method method : {Method::k434, Method::k5455}) {
    const auto [via, T] = random_job(rng, segments);
    const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
    for (Executor* executor : {static_cast<Executor*>(nullptr), static_cast<Executor*>(&pool)}) {
      TimingProblem p;
      ASSERT_TRUE(p.setup(method, via, {}, {}, {}, limits, T));
      p.set_executor(executor);
      ASSERT_TRUE(p.fuses_smoothed_gradient());
      const int m = p.constraints(), nv = p.variables();
      for (double beta : {25.0, 100.0, 500.0}) {
        std::vector<double> x = p.initial_variables();
        for (double& v : x) v += 0.3 * unit(rng);
        // The buffered way, as Optimiser::smooth_cb does it for a model that does not fuse.
        std::vector<double> g(m), grad(nv);
        ASSERT_TRUE(p.evaluate(x, g.data()));
        const double lambda = p.tight_scale();
        double sum = 0.0;
        int kept = 0;
        for (double& v : g) {
          const double e = beta * (v + 1.0 - lambda);
          v = e > -40.0 ? std::exp(e) : 0.0;
          sum += v;
          kept += v > 0.0;
        }
        const double s = lambda + std::log(sum) / beta;
        for (double& w : g) w /= sum * s;
        ASSERT_TRUE(p.weighted_gradient(g, grad));
        // The fused way.
        double smoothed = 0.0;
        std::vector<double> fused(nv, -1.0);
        ASSERT_TRUE(p.evaluate_smoothed(x, beta, smoothed, fused));
        EXPECT_EQ(p.tight_scale(), lambda) << to_string(method);
        EXPECT_EQ(smoothed, s) << to_string(method) << " beta " << beta;
        EXPECT_EQ(fused, grad) << to_string(method) << " beta " << beta;
        // Not trivially equal: some terms count and the gradient is not zero.
        EXPECT_GT(kept, 0);
        double largest = 0.0;
        for (double v : grad) largest = std::max(largest, std::fabs(v));
        EXPECT_GT(largest, 0.0);
        // Without a gradient only the smoothed value.
        double alone = 0.0;
        ASSERT_TRUE(p.evaluate_smoothed(x, beta, alone, {}));
        EXPECT_EQ(alone, s);
        std::vector<double> wrong(nv + 1);
        EXPECT_FALSE(p.evaluate_smoothed(x, beta, alone, wrong));
      }
    }
  }
}

TEST(TimingGradient, SensitivitiesNeedABuild) {
  Interpolator solver;
  std::vector<double> d, p;
  EXPECT_FALSE(solver.sensitivities({}, d, p));
  std::vector<double> u;
  EXPECT_FALSE(solver.adjoint_gradient(u, {}, d, p));
  TimingProblem problem;
  std::vector<double> w, grad;
  EXPECT_FALSE(problem.weighted_gradient(w, grad));
}

}  // namespace
}  // namespace gantry
