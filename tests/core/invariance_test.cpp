// Physical invariances of the interpolation, and accuracy across the scales a gantry meets:
// micrometres to metres, milliseconds to minutes.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gantry/extrema.hpp"
#include "gantry/interpolation.hpp"
#include "random_jobs.hpp"

namespace gantry {
namespace {

class Invariance : public ::testing::TestWithParam<Method> {};

TEST_P(Invariance, ScalingDurationsScalesDerivatives) {
  std::mt19937_64 rng(7);
  for (int job = 0; job < 200; ++job) {
    testing::JobShape shape;
    shape.random_boundary = false;  // rest to rest: time scaling keeps the path
    InterpolationInput in = testing::random_job(GetParam(), rng, shape);
    const auto base = interpolate(in);
    ASSERT_TRUE(base);
    const double lambda = 0.3 + 2.0 * (job % 7) / 7.0;
    for (double& T : in.durations) T *= lambda;
    const auto scaled = interpolate(in);
    ASSERT_TRUE(scaled);
    const double Tb = base.value().duration();
    for (double f : {0.13, 0.5, 0.91}) {
      for (int a = 0; a < 3; ++a) {
        const AxisState s0 = base.value().state(a, f * Tb);
        const AxisState s1 = scaled.value().state(a, f * Tb * lambda);
        const double tol = 1e-9;
        EXPECT_NEAR(s1.p, s0.p, tol * (1 + std::fabs(s0.p)));
        EXPECT_NEAR(s1.v * lambda, s0.v, tol * (1 + std::fabs(s0.v)));
        EXPECT_NEAR(s1.a * lambda * lambda, s0.a, tol * (1 + std::fabs(s0.a)));
        EXPECT_NEAR(s1.j * lambda * lambda * lambda, s0.j, tol * (1 + std::fabs(s0.j)));
      }
    }
  }
}

TEST_P(Invariance, ShiftingPositionsShiftsTrajectory) {
  std::mt19937_64 rng(8);
  for (int job = 0; job < 200; ++job) {
    InterpolationInput in = testing::random_job(GetParam(), rng);
    const auto base = interpolate(in);
    const Eigen::RowVector3d shift(123.4, -56.7, 0.0089);
    in.via_points.rowwise() += shift;
    const auto moved = interpolate(in);
    ASSERT_TRUE(base && moved);
    const double T = base.value().duration();
    for (double f : {0.0, 0.37, 1.0}) {
      for (int a = 0; a < 3; ++a) {
        const AxisState s0 = base.value().state(a, f * T), s1 = moved.value().state(a, f * T);
        EXPECT_NEAR(s1.p - s0.p, shift(a), 1e-9 * 1000.0);
        EXPECT_NEAR(s1.v, s0.v, 1e-9 * (1 + std::fabs(s0.v)));
        EXPECT_NEAR(s1.j, s0.j, 1e-8 * (1 + std::fabs(s0.j)));
      }
    }
  }
}

// Relative accuracy of the via points and the continuity at every scale combination.
TEST_P(Invariance, AccurateFromMicrometresToMetresAndMillisecondsToMinutes) {
  const Method m = GetParam();
  for (double length : {1e-3, 1.0, 1e3}) {   // 1 um, 1 mm, 1 m expressed in mm
    for (double time : {1e-3, 1.0, 60.0}) {  // 1 ms, 1 s, 1 min per segment
      std::mt19937_64 rng(11);
      testing::JobShape shape;
      shape.position_range = length;
      shape.min_duration = 0.5 * time;
      shape.max_duration = 1.5 * time;
      shape.random_boundary = false;
      const InterpolationInput in = testing::random_job(m, rng, shape);
      const auto r = interpolate(in);
      ASSERT_TRUE(r);
      const Trajectory& traj = r.value();
      const auto ex = extrema(traj);
      for (int a = 0; a < 3; ++a) {
        const double vs = std::max(std::fabs(ex[a].velocity.min), ex[a].velocity.max);
        const double as = std::max(std::fabs(ex[a].acceleration.min), ex[a].acceleration.max);
        for (int k = 0; k < traj.segments(); ++k) {
          EXPECT_NEAR(traj.state_in(k, a, traj.knot(k + 1)).p, in.via_points(k + 1, a),
                      1e-9 * length)
              << "length " << length << " time " << time;
          if (k + 1 < traj.segments()) {
            const double t = traj.knot(k + 1);
            EXPECT_NEAR(traj.state_in(k, a, t).v, traj.state_in(k + 1, a, t).v, 1e-9 * vs);
            EXPECT_NEAR(traj.state_in(k, a, t).a, traj.state_in(k + 1, a, t).a, 1e-9 * as);
          }
        }
        EXPECT_NEAR(traj.state(a, 0.0).v, 0.0, 1e-9 * vs);
        EXPECT_NEAR(traj.state(a, traj.duration()).a, 0.0, 1e-9 * as);
      }
    }
  }
}

TEST_P(Invariance, RepeatedViaPointsWork) {
  const Method m = GetParam();
  InterpolationInput in;
  in.method = m;
  in.via_points.resize(6, 3);
  in.via_points << 0, 0, 0,  //
      100, 50, 10,           //
      100, 50, 10,           // dwell: the same point twice (a zero-length segment)
      200, 0, 0,             //
      200, 0, 0,             //
      0, 0, 0;
  in.durations = {0.5, 0.3, 0.6, 0.2, 0.8};
  const auto r = interpolate(in);
  ASSERT_TRUE(r) << r.error().message;
  for (int k = 0; k <= 5; ++k) {
    const double t = k < 5 ? r.value().knot(k) : r.value().duration();
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(r.value().state(a, t).p, in.via_points(k, a), 1e-9);
  }
  for (int a = 0; a < 3; ++a) {
    for (double t = 0; t <= r.value().duration(); t += 0.01) {
      EXPECT_TRUE(std::isfinite(r.value().state(a, t).j));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllMethods, Invariance, ::testing::ValuesIn(kAllMethods),
                         [](const auto& p) { return std::string("m") + to_string(p.param); });

}  // namespace
}  // namespace gantry
