// Properties every interpolation must have, checked on thousands of random jobs per method:
// it passes through every via point, is continuous where the method says, meets the imposed
// boundary values, and agrees with an independent dense formulation.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dense_oracle.hpp"
#include "gantry/extrema.hpp"
#include "gantry/interpolation.hpp"
#include "random_jobs.hpp"

namespace gantry {
namespace {

constexpr int kJobsPerMethod = 2000;
constexpr double kRel = 1e-9;

// Largest |value| of each derivative order 0..3 of an axis over the trajectory: the scale that
// "relative 1e-9" is measured against (a value that crosses zero has no scale of its own).
std::array<double, 4> scales(const Trajectory& traj, int axis) {
  std::array<double, 4> s{};
  const auto ex = extrema(traj)[axis];
  for (int k = 0; k <= traj.segments(); ++k) {
    s[0] = std::max(
        s[0], std::fabs(traj.state(axis, k < traj.segments() ? traj.knot(k) : traj.duration()).p));
  }
  s[1] = std::max(std::fabs(ex.velocity.min), std::fabs(ex.velocity.max));
  s[2] = std::max(std::fabs(ex.acceleration.min), std::fabs(ex.acceleration.max));
  s[3] = std::max(std::fabs(ex.jerk.min), std::fabs(ex.jerk.max));
  for (double& x : s) x = std::max(x, 1e-300);
  return s;
}

double component(const AxisState& s, int r) {
  switch (r) {
    case 0:
      return s.p;
    case 1:
      return s.v;
    case 2:
      return s.a;
    default:
      return s.j;
  }
}

class InterpolationProperties : public ::testing::TestWithParam<Method> {};

TEST_P(InterpolationProperties, ThroughViaPointsContinuousBoundaryMetAndMatchesDense) {
  const Method m = GetParam();
  std::mt19937_64 rng(1234 + static_cast<int>(m));
  Interpolator solver;
  Trajectory traj;
  int oracle_checked = 0;
  for (int job = 0; job < kJobsPerMethod; ++job) {
    testing::JobShape shape;
    shape.random_boundary = (job % 4 != 0);  // a quarter of the jobs rest to rest
    const InterpolationInput in = testing::random_job(m, rng, shape);
    ASSERT_TRUE(solver.build(in, traj)) << "job " << job;
    const int n = traj.segments();
    const int cont = jerk_continuous(m) ? 3 : 2;
    for (int axis = 0; axis < traj.axes(); ++axis) {
      const auto s = scales(traj, axis);
      // Via points, from both sides of every knot.
      for (int k = 0; k < n; ++k) {
        ASSERT_NEAR(traj.state_in(k, axis, traj.knot(k)).p, in.via_points(k, axis), kRel * s[0]);
        ASSERT_NEAR(traj.state_in(k, axis, traj.knot(k + 1)).p, in.via_points(k + 1, axis),
                    kRel * s[0]);
      }
      // Continuity at inner via points.
      for (int k = 0; k + 1 < n; ++k) {
        const AxisState left = traj.state_in(k, axis, traj.knot(k + 1));
        const AxisState right = traj.state_in(k + 1, axis, traj.knot(k + 1));
        for (int r = 1; r <= cont; ++r) {
          ASSERT_NEAR(component(left, r), component(right, r), kRel * s[r])
              << "method " << to_string(m) << " job " << job << " knot " << k + 1 << " order " << r;
        }
      }
      // Imposed boundary values.
      const AxisState first = traj.state_in(0, axis, 0.0);
      const AxisState last = traj.state_in(n - 1, axis, traj.duration());
      auto given = [&](const std::vector<double>& v) { return v.empty() ? 0.0 : v[axis]; };
      ASSERT_NEAR(first.v, given(in.start.velocity), kRel * s[1]);
      ASSERT_NEAR(first.a, given(in.start.acceleration), kRel * s[2]);
      ASSERT_NEAR(last.v, given(in.end.velocity), kRel * s[1]);
      ASSERT_NEAR(last.a, given(in.end.acceleration), kRel * s[2]);
      if (can_impose_start_jerk(m)) {
        ASSERT_NEAR(first.j, given(in.start.jerk), kRel * s[3]);
      }
      if (can_impose_end_jerk(m)) {
        ASSERT_NEAR(last.j, given(in.end.jerk), kRel * s[3]);
      }
    }
    // The dense oracle is O(n^3): compare on every tenth job.
    if (job % 10 == 0) {
      const testing::DenseTrajectory dense = testing::dense_interpolate(in);
      for (int axis = 0; axis < traj.axes(); ++axis) {
        const auto s = scales(traj, axis);
        for (int k = 0; k < n; ++k) {
          // Interior points only: at a knot the two sides of 434's jerk differ by design.
          for (double f : {0.001, 0.31, 0.77, 0.999}) {
            const double t = traj.knot(k) + f * traj.segment_duration(k);
            const AxisState st = traj.state_in(k, axis, t);
            for (int r = 0; r <= 3; ++r) {
              ASSERT_NEAR(component(st, r), dense.derivative(axis, t, r), kRel * s[r])
                  << "method " << to_string(m) << " job " << job << " t " << t << " order " << r;
            }
          }
        }
      }
      ++oracle_checked;
    }
  }
  EXPECT_EQ(oracle_checked, kJobsPerMethod / 10);
}

TEST_P(InterpolationProperties, JerkJumpsAtViaPointsOnlyFor434) {
  const Method m = GetParam();
  std::mt19937_64 rng(99);
  const InterpolationInput in = testing::random_job(m, rng, {5, 5});
  const auto traj = interpolate(in);
  ASSERT_TRUE(traj);
  double max_jump = 0.0;
  for (int k = 0; k + 1 < traj.value().segments(); ++k) {
    const double t = traj.value().knot(k + 1);
    max_jump = std::max(max_jump, std::fabs(traj.value().state_in(k, 0, t).j -
                                            traj.value().state_in(k + 1, 0, t).j));
  }
  if (m == Method::k434) {
    EXPECT_GT(max_jump, 1.0);  // 434 keeps only v and a continuous
  } else {
    EXPECT_LT(max_jump, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(AllMethods, InterpolationProperties, ::testing::ValuesIn(kAllMethods),
                         [](const auto& p) { return std::string("m") + to_string(p.param); });

}  // namespace
}  // namespace gantry
