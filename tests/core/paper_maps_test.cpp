// The paper's single-segment maps (coefficients from boundary values) checked against segments of
// trajectories the production solver built: Eq. 4 and 8 on 445, Eq. 22 on 545, Eq. 24 and 25 (as
// corrected in MATH.md) on 5455. The misprinted entries are shown to disagree.

#include <gtest/gtest.h>

#include <cmath>

#include "dense_oracle.hpp"
#include "gantry/interpolation.hpp"

namespace gantry {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Raw-time coefficients B_1..B_d+1 (of t^0..t^d) of segment k, axis 0.
VectorXd raw_coefficients(const Trajectory& traj, int k) {
  const int d = traj.degree(k);
  const double T = traj.segment_duration(k);
  VectorXd b(d + 1);
  for (int i = 0; i <= d; ++i) b(i) = traj.coefficients(k, 0)[i] / std::pow(T, i);
  return b;
}

Trajectory build(Method m, int points, unsigned seed) {
  InterpolationInput in;
  in.method = m;
  in.via_points.resize(points, 1);
  for (int i = 0; i < points; ++i) in.via_points(i, 0) = 10.0 * i + 37.0 * std::sin(seed + 1.3 * i);
  for (int k = 0; k + 1 < points; ++k) in.durations.push_back(0.4 + 0.3 * std::cos(0.7 * k + seed));
  in.start.velocity = {12.0};
  in.start.acceleration = {-30.0};
  in.end.velocity = {-7.0};
  in.end.acceleration = {25.0};
  if (can_impose_start_jerk(m)) in.start.jerk = {140.0};
  if (can_impose_end_jerk(m)) in.end.jerk = {-90.0};
  auto r = interpolate(in);
  EXPECT_TRUE(r) << r.error().message;
  return r.value();
}

void expect_close(const VectorXd& a, const VectorXd& b) {
  ASSERT_EQ(a.size(), b.size());
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  for (int i = 0; i < a.size(); ++i)
    EXPECT_NEAR(a(i), b(i), 1e-9 * scale) << "coefficient " << i + 1;
}

AxisState at(const Trajectory& t, int k, double time) { return t.state_in(k, 0, time); }

TEST(PaperMaps, Eq4QuarticFromStartPVAEndPV) {
  const Trajectory traj = build(Method::k445, 6, 1);
  for (int k = 0; k + 1 < traj.segments(); ++k) {  // every quartic segment of 445
    const double T = traj.segment_duration(k);
    const AxisState s = at(traj, k, traj.knot(k)), e = at(traj, k, traj.knot(k + 1));
    MatrixXd M(5, 5);
    M << 1, 0, 0, 0, 0,   //
        0, 1, 0, 0, 0,    //
        0, 0, 0.5, 0, 0,  //
        -4 / std::pow(T, 3), -3 / std::pow(T, 2), -1 / T, 4 / std::pow(T, 3), -1 / std::pow(T, 2),
        3 / std::pow(T, 4), 2 / std::pow(T, 3), 1 / (2 * T * T), -3 / std::pow(T, 4),
        1 / std::pow(T, 3);
    VectorXd x(5);
    x << s.p, s.v, s.a, e.p, e.v;
    expect_close(raw_coefficients(traj, k), M * x);
  }
}

MatrixXd eq8(double T) {
  MatrixXd M(6, 6);
  M << 1, 0, 0, 0, 0, 0,   //
      0, 1, 0, 0, 0, 0,    //
      0, 0, 0.5, 0, 0, 0,  //
      -10 / std::pow(T, 3), -6 / std::pow(T, 2), -3 / (2 * T), 10 / std::pow(T, 3),
      -4 / std::pow(T, 2), 1 / (2 * T), 15 / std::pow(T, 4), 8 / std::pow(T, 3), 3 / (2 * T * T),
      -15 / std::pow(T, 4), 7 / std::pow(T, 3), -1 / (T * T), -6 / std::pow(T, 5),
      -3 / std::pow(T, 4), -1 / (2 * std::pow(T, 3)), 6 / std::pow(T, 5), -3 / std::pow(T, 4),
      1 / (2 * std::pow(T, 3));
  return M;
}

TEST(PaperMaps, Eq8QuinticFromPVAAtBothEnds) {
  const Trajectory traj = build(Method::k445, 5, 2);
  const int k = traj.segments() - 1;  // 445's last segment
  const double T = traj.segment_duration(k);
  const AxisState s = at(traj, k, traj.knot(k)), e = at(traj, k, traj.knot(k + 1));
  VectorXd x(6);
  x << s.p, s.v, s.a, e.p, e.v, e.a;
  expect_close(raw_coefficients(traj, k), eq8(T) * x);
}

TEST(PaperMaps, Eq22QuinticFromStartPVAJEndPV) {
  const Trajectory traj = build(Method::k545, 5, 3);
  const double T = traj.segment_duration(0);  // 545's first segment
  const AxisState s = at(traj, 0, 0.0), e = at(traj, 0, traj.knot(1));
  MatrixXd M(6, 6);
  M << 1, 0, 0, 0, 0, 0,       //
      0, 1, 0, 0, 0, 0,        //
      0, 0, 0.5, 0, 0, 0,      //
      0, 0, 0, 1.0 / 6, 0, 0,  //
      -5 / std::pow(T, 4), -4 / std::pow(T, 3), -3 / (2 * T * T), -1 / (3 * T), 5 / std::pow(T, 4),
      -1 / std::pow(T, 3), 4 / std::pow(T, 5), 3 / std::pow(T, 4), 1 / std::pow(T, 3),
      1 / (6 * T * T), -4 / std::pow(T, 5), 1 / std::pow(T, 4);
  VectorXd x(6);
  x << s.p, s.v, s.a, s.j, e.p, e.v;
  expect_close(raw_coefficients(traj, 0), M * x);
}

TEST(PaperMaps, Eq24CorrectedRow6AndMisprintDisagrees) {
  const Trajectory traj = build(Method::k5455, 6, 4);
  const int k = traj.segments() - 2;  // 5455's second-to-last (quintic) segment
  const double T = traj.segment_duration(k);
  const AxisState s = at(traj, k, traj.knot(k)), e = at(traj, k, traj.knot(k + 1));
  VectorXd x(6);
  x << s.p, s.v, s.a, e.p, e.v, e.a;
  const VectorXd b = raw_coefficients(traj, k);
  expect_close(b, eq8(T) * x);  // the corrected Eq. 24 is Eq. 8
  // As printed, row 6 reads [-6/T^5, -1/T^4, -1/(2T^3), 6/T^3, -3/T^4, 1/(2T^3)].
  Eigen::RowVectorXd printed(6);
  printed << -6 / std::pow(T, 5), -1 / std::pow(T, 4), -1 / (2 * std::pow(T, 3)),
      6 / std::pow(T, 3), -3 / std::pow(T, 4), 1 / (2 * std::pow(T, 3));
  EXPECT_GT(std::fabs(printed.dot(x) - b(5)), 1e-3 * std::fabs(b(5)));
}

TEST(PaperMaps, Eq25CorrectedAndMisprintDisagrees) {
  const Trajectory traj = build(Method::k5455, 6, 5);
  const int k = traj.segments() - 1;  // 5455's last segment
  const double T = traj.segment_duration(k);
  const AxisState s = at(traj, k, traj.knot(k)), e = at(traj, k, traj.knot(k + 1));
  auto M = [&](double row3_col6) {
    MatrixXd m(6, 6);
    m << 1, 0, 0, 0, 0, 0,  //
        0, 1, 0, 0, 0, 0,   //
        -10 / (T * T), -4 / T, 10 / (T * T), -6 / T, 1.5, row3_col6, 20 / std::pow(T, 3),
        6 / (T * T), -20 / std::pow(T, 3), 14 / (T * T), -4 / T, 0.5, -15 / std::pow(T, 4),
        -4 / std::pow(T, 3), 15 / std::pow(T, 4), -11 / std::pow(T, 3), 7 / (2 * T * T),
        -1 / (2 * T), 4 / std::pow(T, 5), 1 / std::pow(T, 4), -4 / std::pow(T, 5),
        3 / std::pow(T, 4), -1 / std::pow(T, 3), 1 / (6 * T * T);
    return m;
  };
  VectorXd x(6);
  x << s.p, s.v, e.p, e.v, e.a, e.j;
  const VectorXd b = raw_coefficients(traj, k);
  expect_close(b, M(-T / 6) * x);
  EXPECT_GT(std::fabs((M(-1 / (6 * T)) * x)(2) - b(2)), 1e-3 * std::fabs(b(2)));
}

TEST(PaperMaps, HermiteOracleReproducesEq8) {
  // The oracle's own single-segment fit agrees with Eq. 8, so it is a fair judge above.
  const double T = 0.7;
  const VectorXd b = testing::hermite_fit(5, T, {1.0, 2.0, -3.0}, {4.0, -5.0, 6.0});
  VectorXd x(6);
  x << 1.0, 2.0, -3.0, 4.0, -5.0, 6.0;
  expect_close(b, eq8(T) * x);
}

}  // namespace
}  // namespace gantry
