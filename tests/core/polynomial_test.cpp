#include "gantry/polynomial.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace gantry::poly {
namespace {

TEST(Polynomial, DerivativeAndEvaluate) {
  const double c[] = {1, 2, 3, 4, 5, 6};
  double d[6];
  ASSERT_EQ(derivative(c, 5, 2, d), 3);
  // d2/dx2 of sum c_i x^i = 6 + 24x + 60x^2 + 120x^3
  EXPECT_DOUBLE_EQ(d[0], 6);
  EXPECT_DOUBLE_EQ(d[3], 120);
  EXPECT_DOUBLE_EQ(evaluate(d, 3, 0.5), 6 + 12 + 15 + 15);
  EXPECT_EQ(derivative(c, 2, 3, d), -1);
}

TEST(Polynomial, RootsOfProductsOfKnownFactors) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 5000; ++trial) {
    // (x - r1)(x - r2)(x - r3)(x - r4) scaled, with roots well separated in [0, 1].
    double r[4];
    for (double& x : r) x = u(rng);
    std::sort(r, r + 4);
    bool separated = true;
    for (int i = 0; i < 3; ++i) separated &= (r[i + 1] - r[i] > 1e-3);
    if (!separated) continue;
    double c[5] = {1, 0, 0, 0, 0};
    int deg = 0;
    for (double root : r) {
      for (int i = deg + 1; i >= 1; --i) c[i] = c[i - 1] - root * c[i];
      c[0] = -root * c[0];
      ++deg;
    }
    for (double& x : c) x *= 37.5;
    double found[5];
    ASSERT_EQ(roots_in_unit_interval(c, 4, found), 4) << trial;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(found[i], r[i], 1e-9);
  }
}

TEST(Polynomial, RootsOutsideTheIntervalAreNotReported) {
  const double c[] = {2.0, -3.0, 1.0};  // (x - 1)(x - 2): only x = 1 is in [0, 1]
  double r[2];
  ASSERT_EQ(roots_in_unit_interval(c, 2, r), 1);
  EXPECT_DOUBLE_EQ(r[0], 1.0);
  const double none[] = {1.0, 0.0, 1.0};  // x^2 + 1
  EXPECT_EQ(roots_in_unit_interval(none, 2, r), 0);
}

TEST(Polynomial, RangeIsExactAndNeverBelowDenseSampling) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    double c[6];
    for (double& x : c) x = g(rng);
    const Range r = range_on_unit_interval(c, 5);
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i <= 20000; ++i) {
      const double v = evaluate(c, 5, i / 20000.0);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    EXPECT_LE(r.min, lo + 1e-12);
    EXPECT_GE(r.max, hi - 1e-12);
    EXPECT_NEAR(r.min, lo, 1e-6);  // sampling at 5e-5 is within 1e-6 of the true extremum here
    EXPECT_NEAR(r.max, hi, 1e-6);
    EXPECT_NEAR(evaluate(c, 5, r.max_at), r.max, 1e-12);
  }
}

// The shared computation of the planner's evaluations against one range per derivative:
// random polynomials of every degree, some with leading coefficients near rounding (where the
// effective degree drops) and some with a double critical point.
TEST(Polynomial, DerivativeRangesAreTheRangesOfTheDerivatives) {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  int quintics = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const int deg = trial % 6;
    double c[6] = {};
    for (int i = 0; i <= deg; ++i) c[i] = g(rng) * std::pow(10.0, static_cast<int>(rng() % 7) - 3);
    if (trial % 7 == 0) c[deg] *= 1e-16;
    if (trial % 11 == 0 && deg == 5) {
      // (x - 0.5)^2 (x^3 + ...) : a double root of the second derivative's neighbourhood
      c[0] = 0.25, c[1] = -1.0, c[2] = 1.0, c[3] = g(rng), c[4] = 0.0, c[5] = g(rng);
    }
    Range ranges[3];
    derivative_ranges(c, deg, ranges);
    for (int r = 1; r <= 3; ++r) {
      double d[6];
      const int dd = derivative(c, deg, r, d);
      Range want;
      if (dd >= 0) want = range_on_unit_interval(d, dd);
      const Range& got = ranges[r - 1];
      double scale = 1e-300;
      for (int i = 0; i <= std::max(dd, 0); ++i) scale += std::fabs(d[i]);
      EXPECT_NEAR(got.min, want.min, 1e-13 * scale) << trial << " r " << r;
      EXPECT_NEAR(got.max, want.max, 1e-13 * scale) << trial << " r " << r;
      if (dd >= 0) {
        EXPECT_NEAR(evaluate(d, dd, got.min_at), got.min, 1e-13 * scale) << trial << " r " << r;
        EXPECT_NEAR(evaluate(d, dd, got.max_at), got.max, 1e-13 * scale) << trial << " r " << r;
      }
    }
    quintics += deg == 5;
  }
  EXPECT_GT(quintics, 3000);
}

TEST(Polynomial, IntegralOfSquare) {
  const double c[] = {1.0, 2.0};  // integral of (1 + 2x)^2 on [0, 1] = 1 + 2 + 4/3
  EXPECT_NEAR(integral_of_square(c, 1), 13.0 / 3.0, 1e-15);
}

}  // namespace
}  // namespace gantry::poly
