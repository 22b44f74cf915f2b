// Tests of the closed-form jerk-limited optimum (core/include/gantry/s_curve.hpp): Ruckig's
// durations, exactness of every profile by propagation, a brute-force search of the profile
// family, and the planner's search in a different function space, which must never beat it.

#include "gantry/s_curve.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "peers_moves.hpp"
#include "random_limits.hpp"

namespace gantry {
namespace {

using Random = testing::RandomLimits;

TEST(SCurve, RuckigDurations) {
  // PEERS.md: Ruckig 0.17.3, rest to rest, v 225 mm/s, a 2400 mm/s^2, j 2400 mm/s^3 on all
  // axes, time synchronisation: the duration is the slowest axis's.
  const Limits l = Limits::symmetric(3, 225, 2400, 2400);
  const double origin[3] = {0, 0, 0};
  for (const bench::PeersMove& mv : bench::kPeersMoves) {
    const double to[3] = {mv.x, mv.y, mv.z};
    EXPECT_NEAR(jerk_limited_optimum(origin, to, l), mv.ruckig_duration, 1e-6) << mv.x;
  }
}

// Every profile starts and ends at rest, covers exactly its distance, and never leaves its
// limits (checked at every phase boundary and at the velocity's turning points).
TEST(SCurve, ProfilesAreExactAndWithinLimits) {
  Random gen(11);
  for (int c = 0; c < 3000; ++c) {
    const AxisLimits l = gen.limits();
    const double d = gen.distance();
    const SCurve s = s_curve(d, l);
    ASSERT_GT(s.duration(), 0.0) << c;
    // Propagated phase by phase (a time sum as long as a cruise of hours would round away the
    // microsecond jerk phases after it).
    const double vs = std::max(l.v_max, -l.v_min), as = std::max(l.a_max, -l.a_min);
    double p = 0.0, v = 0.0, a = 0.0;
    for (std::size_t i = 0; i < s.phases.size(); ++i) {
      const JerkPhase& ph = s.phases[i];
      if (i == 3) {
        // The acceleration is over at the peak velocity; what is left is rounding, which a
        // cruise of hours would integrate into the position.
        ASSERT_NEAR(a, 0.0, 1e-12 * as) << c;
        ASSERT_NEAR(v, s.peak_velocity, 1e-12 * vs) << c;
        a = 0.0;
      }
      ASSERT_GE(ph.duration, 0.0) << c;
      ASSERT_LE(ph.jerk, l.j_max) << c;
      ASSERT_GE(ph.jerk, l.j_min) << c;
      for (double f : {0.25, 0.5, 0.75, 1.0}) {
        const double h = f * ph.duration, j = ph.jerk;
        const double vh = v + h * (a + 0.5 * h * j), ah = a + h * j;
        ASSERT_LE(vh, l.v_max * (1 + 1e-12)) << c;
        ASSERT_GE(vh, l.v_min * (1 + 1e-12)) << c;
        ASSERT_LE(ah, l.a_max * (1 + 1e-12)) << c;
        ASSERT_GE(ah, l.a_min * (1 + 1e-12)) << c;
        // Moving one way only: the optimum never turns back.
        ASSERT_GE(vh * d, -1e-9 * vs * std::fabs(d)) << c;
      }
      const double h = ph.duration, j = ph.jerk;
      p += h * (v + h * (0.5 * a + h * j / 6.0));
      v += h * (a + 0.5 * h * j);
      a += h * j;
    }
    ASSERT_NEAR(p, d, 1e-12 * std::fabs(d)) << c;
    ASSERT_NEAR(v, 0.0, 1e-12 * vs) << c;
    ASSERT_NEAR(a, 0.0, 1e-12 * as) << c;
    EXPECT_EQ(s_curve(-d, l).duration(),
              s_curve(d, AxisLimits{-l.v_max, -l.v_min, -l.a_max, -l.a_min, -l.j_max, -l.j_min})
                  .duration())
        << "mirror symmetry, case " << c;
  }
}

// Brute force over the family the closed form optimises in: for every peak velocity w and
// peak accelerations of the two changes on a grid (each change a trapezoid or triangle with the
// jerk limits as flanks), the move's duration. None is shorter than the closed form, and the
// best is close to it.
TEST(SCurve, NoProfileOnAGridIsFaster) {
  Random gen(5);
  for (int c = 0; c < 40; ++c) {
    const AxisLimits l = gen.limits();
    const double d = std::fabs(gen.distance());
    const double best = s_curve(d, l).duration();
    const double ku = 1.0 / l.j_max, kd = -1.0 / l.j_min, k = ku + kd;
    double grid_best = std::numeric_limits<double>::infinity();
    const int n = 60;
    // Peak velocities up to the limit or twice the optimum's, whichever is lower.
    const double w_top = std::min(l.v_max, 2.0 * s_curve(d, l).peak_velocity);
    for (int iw = 1; iw <= n; ++iw) {
      const double w = w_top * iw / n;
      const double top = std::sqrt(2.0 * w / k);
      for (int i1 = 1; i1 <= n; ++i1) {
        const double a1 = std::min(l.a_max, top) * i1 / n;
        for (int i2 = 1; i2 <= n; ++i2) {
          const double a2 = std::min(-l.a_min, top) * i2 / n;
          std::array<JerkPhase, 7> ph = {
              JerkPhase{a1 * ku, l.j_max}, JerkPhase{(w - 0.5 * a1 * a1 * k) / a1, 0.0},
              JerkPhase{a1 * kd, l.j_min}, JerkPhase{0.0, 0.0},
              JerkPhase{a2 * kd, l.j_min}, JerkPhase{(w - 0.5 * a2 * a2 * k) / a2, 0.0},
              JerkPhase{a2 * ku, l.j_max}};
          double T = 0.0;
          for (const JerkPhase& p : ph) T += p.duration;
          const double covered = jerk_profile_state(ph, T).p;
          if (covered > d) continue;  // would need a negative cruise
          grid_best = std::min(grid_best, T + (d - covered) / w);
        }
      }
    }
    ASSERT_TRUE(std::isfinite(grid_best)) << c;
    EXPECT_GE(grid_best, best * (1 - 1e-12)) << "case " << c;
    EXPECT_LE(grid_best, best * 1.2) << "case " << c;
  }
}

// The planner's search, with 434 and extra virtual via points (a piecewise cubic / quartic
// function space with free knots, jerk free to jump), is a numeric optimiser independent of the
// closed form: it must never find a faster move, and it comes close to it.
TEST(SCurve, SearchNeverBeatsTheClosedForm) {
  Random gen(3);
  double closest = 1e9;
  for (int c = 0; c < 8; ++c) {
    PlanRequest r;
    r.method = Method::k434;
    r.options.point_to_point = false;
    r.options.extra_virtual_points = 4;
    const int axes = 1 + c % 2;
    r.via_points = Eigen::MatrixXd::Zero(2, axes);
    r.limits.axes.clear();
    for (int a = 0; a < axes; ++a) {
      r.limits.axes.push_back(gen.limits());
      r.via_points(1, a) = gen.distance();
    }
    const auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    const Eigen::RowVectorXd from = r.via_points.row(0), to = r.via_points.row(1);
    const double opt = jerk_limited_optimum({from.data(), static_cast<std::size_t>(axes)},
                                            {to.data(), static_cast<std::size_t>(axes)}, r.limits);
    const double ratio = p.value().metrics.duration / opt;
    EXPECT_GE(ratio, 1.0 - 1e-9) << "case " << c;
    closest = std::min(closest, ratio);
  }
  EXPECT_LE(closest, 1.01);
}

}  // namespace
}  // namespace gantry
