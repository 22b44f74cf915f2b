// Sampling on the cycle grid, exact extrema against dense sampling, the jerk integral against
// numerical quadrature, and that sampling allocates nothing.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <random>

#include "alloc_counter.hpp"
#include "gantry/extrema.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/metrics.hpp"
#include "gantry/sampling.hpp"
#include "random_jobs.hpp"

namespace gantry {
namespace {

Trajectory example(Method m, unsigned seed = 21) {
  std::mt19937_64 rng(seed);
  auto r = interpolate(testing::random_job(m, rng, {6, 6}));
  EXPECT_TRUE(r);
  return r.value();
}

TEST(Sampling, CountAndLastSampleAtExactlyTheEnd) {
  EXPECT_EQ(sample_count(1.0, 0.001), 1001u);     // end on the grid
  EXPECT_EQ(sample_count(1.0005, 0.001), 1002u);  // one extra sample at the end
  EXPECT_DOUBLE_EQ(sample_time(1001, 1.0005, 0.001), 1.0005);
  EXPECT_DOUBLE_EQ(sample_time(1000, 1.0005, 0.001), 1.0);
  EXPECT_EQ(sample_count(0.3, 0.1), 4u);  // 0.3 / 0.1 is 2.9999999999999996 in doubles
}

TEST(Sampling, ChunksEqualOneShotAndMatchEvaluation) {
  const Trajectory traj = example(Method::k5455);
  const double period = 0.001;
  const std::size_t count = sample_count(traj.duration(), period);
  const std::size_t stride = sample_stride(traj.axes());
  std::vector<double> all(count * stride), chunk(97 * stride);
  ASSERT_EQ(sample(traj, period, 0, all), count);
  std::size_t done = 0;
  while (done < count) {
    const std::size_t got = sample(traj, period, done, chunk);
    ASSERT_GT(got, 0u);
    for (std::size_t i = 0; i < got * stride; ++i) ASSERT_EQ(chunk[i], all[done * stride + i]);
    done += got;
  }
  EXPECT_EQ(sample(traj, period, count, chunk), 0u);
  EXPECT_DOUBLE_EQ(all[(count - 1) * stride], traj.duration());
  for (std::size_t i = 0; i < count; i += 37) {
    const double t = all[i * stride];
    for (int a = 0; a < traj.axes(); ++a) {
      const AxisState s = traj.state(a, t);
      EXPECT_NEAR(all[i * stride + 1 + 4 * a], s.p, 1e-9);
      EXPECT_NEAR(all[i * stride + 4 + 4 * a], s.j, 1e-6 * (1 + std::fabs(s.j)));
    }
  }
}

TEST(Sampling, DoesNotAllocate) {
  const Trajectory traj = example(Method::k545);
  std::vector<double> buffer(256 * sample_stride(traj.axes()));
  gantry::test::start_counting_allocations();
  std::size_t done = 0, got = 0;
  while ((got = sample(traj, 0.00025, done, buffer)) > 0) done += got;
  EXPECT_EQ(gantry::test::stop_counting_allocations(), 0);
  EXPECT_EQ(done, sample_count(traj.duration(), 0.00025));
}

TEST(Interpolator, ReusedSolverDoesNotAllocateForTheSameJobSize) {
  std::mt19937_64 rng(4);
  const InterpolationInput in = testing::random_job(Method::k5455, rng, {8, 8});
  Interpolator solver;
  Trajectory traj;
  ASSERT_TRUE(solver.build(in, traj));
  gantry::test::start_counting_allocations();
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(solver.build(in, traj));
  EXPECT_EQ(gantry::test::stop_counting_allocations(), 0);
}

class Extrema : public ::testing::TestWithParam<Method> {};

TEST_P(Extrema, ExactPeaksBoundDenseSamplingTightly) {
  for (unsigned seed = 0; seed < 50; ++seed) {
    const Trajectory traj = example(GetParam(), seed);
    const auto ex = extrema(traj);
    const Metrics m = compute_metrics(traj);
    for (int a = 0; a < traj.axes(); ++a) {
      double vmax = -1e300, amin = 1e300, jmax = 0.0, jint = 0.0, smax = 0.0;
      const int steps = 200000;
      const double dt = traj.duration() / steps;
      for (int i = 0; i <= steps; ++i) {
        const AxisState s = traj.state(a, i * dt);
        vmax = std::max(vmax, s.v);
        amin = std::min(amin, s.a);
        jmax = std::max(jmax, std::fabs(s.j));
        smax = std::max(smax, std::fabs(s.s));
      }
      // Three-point Gauss-Legendre per segment is exact for j^2 (degree <= 4): an independent
      // check of the closed-form jerk integral.
      for (int k = 0; k < traj.segments(); ++k) {
        const double T = traj.segment_duration(k);
        const double nodes[] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
        const double weights[] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
        for (int i = 0; i < 3; ++i) {
          const double j = traj.state_in(k, a, traj.knot(k) + nodes[i] * T).j;
          jint += weights[i] * j * j * T;
        }
      }
      // Sampling can miss a peak by at most (slope bound) x (step): the next derivative's peak
      // times dt. The exact value must lie outside the sampled one, and within that bound.
      const double amax_abs = m.peak_acceleration[a];
      EXPECT_GE(ex[a].velocity.max, vmax - 1e-9 * std::fabs(vmax));
      EXPECT_NEAR(ex[a].velocity.max, vmax, amax_abs * dt + 1e-9);
      EXPECT_LE(ex[a].acceleration.min, amin + 1e-9 * std::fabs(amin));
      EXPECT_NEAR(ex[a].acceleration.min, amin, m.peak_jerk[a] * dt + 1e-9);
      EXPECT_GE(m.peak_jerk[a], jmax - 1e-9 * jmax);
      EXPECT_NEAR(m.peak_jerk[a], jmax, 1.01 * smax * dt + 1e-9);
      EXPECT_NEAR(m.jerk_integral[a], jint, 1e-10 * jint);
      // The reported time of the peak is where the peak is.
      EXPECT_NEAR(traj.state(a, ex[a].velocity.max_time).v, ex[a].velocity.max,
                  1e-9 * (1 + std::fabs(vmax)));
    }
    EXPECT_NEAR(m.jerk_integral_total, m.jerk_integral[0] + m.jerk_integral[1] + m.jerk_integral[2],
                1e-12 * m.jerk_integral_total);
    EXPECT_DOUBLE_EQ(m.duration, traj.duration());
  }
}

INSTANTIATE_TEST_SUITE_P(AllMethods, Extrema, ::testing::ValuesIn(kAllMethods),
                         [](const auto& p) { return std::string("m") + to_string(p.param); });

}  // namespace
}  // namespace gantry
