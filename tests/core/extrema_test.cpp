// Exact extrema (core/src/extrema.cpp) on trajectories whose peaks are known in closed form:
// the value, the absolute time and the segment are right, an interior peak between samples is
// found, and a dense sampling never exceeds what extrema() reports.
#include "gantry/extrema.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

namespace gantry {
namespace {

// Two segments on one axis: p(t) = 3 t^2 - t^3 on [0, 2] (v = 6t - 3t^2 peaks at 3 mm/s at
// t = 1 s, a = 6 - 6t runs from 6 to -6, j = -6), then at rest at p = 4 for 1 s.
Trajectory cubic_then_rest() {
  Trajectory t;
  const std::array<double, 2> durations{2.0, 1.0};
  const std::array<int, 2> degrees{3, 3};
  t.reset(1, durations, degrees);
  // In normalised time tau = t / 2: p = 12 tau^2 - 8 tau^3.
  double* c0 = t.coefficients(0, 0);
  c0[2] = 12.0;
  c0[3] = -8.0;
  t.coefficients(1, 0)[0] = 4.0;
  return t;
}

TEST(Extrema, AnInteriorVelocityPeakIsFoundWithItsTime) {
  const Trajectory t = cubic_then_rest();
  const ValueRange v = trajectory_range(t, 0, Derivative::kVelocity);
  EXPECT_NEAR(v.max, 3.0, 1e-12);
  EXPECT_NEAR(v.max_time, 1.0, 1e-9);
  EXPECT_NEAR(v.min, 0.0, 1e-12);
}

TEST(Extrema, AccelerationAndJerkRangesSpanTheSegments) {
  const Trajectory t = cubic_then_rest();
  const ValueRange a = trajectory_range(t, 0, Derivative::kAcceleration);
  EXPECT_NEAR(a.max, 6.0, 1e-12);
  EXPECT_NEAR(a.max_time, 0.0, 1e-12);
  EXPECT_NEAR(a.min, -6.0, 1e-12);
  EXPECT_NEAR(a.min_time, 2.0, 1e-12);
  // The jerk is -6 on the cubic and 0 at rest: both segments count.
  const ValueRange j = trajectory_range(t, 0, Derivative::kJerk);
  EXPECT_NEAR(j.min, -6.0, 1e-12);
  EXPECT_NEAR(j.max, 0.0, 1e-12);
  EXPECT_GE(j.max_time, 2.0);
}

TEST(Extrema, ASegmentsRangeIsItsOwn) {
  const Trajectory t = cubic_then_rest();
  const ValueRange rest = segment_range(t, 1, 0, Derivative::kVelocity);
  EXPECT_NEAR(rest.min, 0.0, 1e-12);
  EXPECT_NEAR(rest.max, 0.0, 1e-12);
  EXPECT_GE(rest.max_time, 2.0);
  EXPECT_LE(rest.max_time, 3.0);
  const ValueRange p = trajectory_range(t, 0, Derivative::kPosition);
  EXPECT_NEAR(p.min, 0.0, 1e-12);
  EXPECT_NEAR(p.max, 4.0, 1e-12);
}

TEST(Extrema, SamplingNeverExceedsTheExactRangeAndACoarseGridMissesThePeak) {
  const Trajectory t = cubic_then_rest();
  const std::vector<AxisExtrema> e = extrema(t);
  ASSERT_EQ(e.size(), 1u);
  double v_max = -1e9, a_max = -1e9, j_min = 1e9;
  for (int i = 0; i <= 30000; ++i) {
    const AxisState s = t.state(0, 3.0 * i / 30000.0);
    v_max = std::max(v_max, s.v);
    a_max = std::max(a_max, s.a);
    j_min = std::min(j_min, s.j);
  }
  EXPECT_LE(v_max, e[0].velocity.max + 1e-12);
  EXPECT_NEAR(v_max, e[0].velocity.max, 1e-6);
  EXPECT_LE(a_max, e[0].acceleration.max + 1e-12);
  EXPECT_GE(j_min, e[0].jerk.min - 1e-12);
  // Samples every 0.3 s straddle t = 1 s: the sampled peak is below the true one.
  double coarse = -1e9;
  for (double s = 0.15; s < 3.0; s += 0.3) coarse = std::max(coarse, t.state(0, s).v);
  EXPECT_LT(coarse, e[0].velocity.max - 1e-3);
}

}  // namespace
}  // namespace gantry
