#include "dense_oracle.hpp"

#include <cmath>

namespace gantry::testing {

namespace {

// d^r/dt^r of t^i at t: i!/(i-r)! t^(i-r).
double monomial_derivative(int i, int r, double t) {
  if (r > i) return 0.0;
  double f = 1.0;
  for (int m = 0; m < r; ++m) f *= static_cast<double>(i - m);
  return f * std::pow(t, i - r);
}

}  // namespace

int DenseTrajectory::segment_at(double t) const {
  const int n = static_cast<int>(degrees.size());
  for (int k = 0; k < n; ++k) {
    if (t < knots[k + 1]) return k;
  }
  return n - 1;
}

double DenseTrajectory::derivative(int axis, double t, int r) const {
  const int k = segment_at(t);
  const double s = t - knots[k];
  double v = 0.0;
  for (int i = 0; i <= degrees[k]; ++i)
    v += coefficients[k](i, axis) * monomial_derivative(i, r, s);
  return v;
}

DenseTrajectory dense_interpolate(const InterpolationInput& in) {
  const int n = static_cast<int>(in.durations.size());
  const int axes = static_cast<int>(in.via_points.cols());
  DenseTrajectory d;
  d.degrees = segment_degrees(in.method, n);
  d.knots.assign(n + 1, 0.0);
  for (int k = 0; k < n; ++k) d.knots[k + 1] = d.knots[k] + in.durations[k];
  std::vector<int> offset(n + 1, 0);
  for (int k = 0; k < n; ++k) offset[k + 1] = offset[k] + d.degrees[k] + 1;
  const int N = offset[n];

  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N, N);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(N, axes);
  int row = 0;
  // Condition "r-th derivative of segment k at local time s equals rhs".
  auto condition = [&](int k, double s, int r, const Eigen::RowVectorXd& rhs) {
    for (int i = 0; i <= d.degrees[k]; ++i) A(row, offset[k] + i) = monomial_derivative(i, r, s);
    B.row(row) = rhs;
    ++row;
  };
  auto boundary = [&](const std::vector<double>& v) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(axes);
    for (int a = 0; a < static_cast<int>(v.size()); ++a) r(a) = v[a];
    return r;
  };
  const bool jerk_cont = jerk_continuous(in.method);
  // 2n position conditions.
  for (int k = 0; k < n; ++k) {
    condition(k, 0.0, 0, in.via_points.row(k));
    condition(k, in.durations[k], 0, in.via_points.row(k + 1));
  }
  // Continuity at the n - 1 inner via points.
  for (int k = 0; k + 1 < n; ++k) {
    for (int r = 1; r <= (jerk_cont ? 3 : 2); ++r) {
      for (int i = 0; i <= d.degrees[k]; ++i)
        A(row, offset[k] + i) = monomial_derivative(i, r, in.durations[k]);
      for (int i = 0; i <= d.degrees[k + 1]; ++i)
        A(row, offset[k + 1] + i) = -monomial_derivative(i, r, 0.0);
      ++row;
    }
  }
  // Boundary conditions.
  condition(0, 0.0, 1, boundary(in.start.velocity));
  condition(0, 0.0, 2, boundary(in.start.acceleration));
  if (can_impose_start_jerk(in.method)) condition(0, 0.0, 3, boundary(in.start.jerk));
  condition(n - 1, in.durations[n - 1], 1, boundary(in.end.velocity));
  condition(n - 1, in.durations[n - 1], 2, boundary(in.end.acceleration));
  if (can_impose_end_jerk(in.method))
    condition(n - 1, in.durations[n - 1], 3, boundary(in.end.jerk));

  // Equilibrate rows before the dense solve.
  for (int i = 0; i < N; ++i) {
    const double s = A.row(i).cwiseAbs().maxCoeff();
    A.row(i) /= s;
    B.row(i) /= s;
  }
  const Eigen::MatrixXd X = A.fullPivLu().solve(B);
  for (int k = 0; k < n; ++k) d.coefficients.push_back(X.middleRows(offset[k], d.degrees[k] + 1));
  return d;
}

Eigen::VectorXd hermite_fit(int degree, double T, const std::vector<double>& at_start,
                            const std::vector<double>& at_end) {
  const int N = degree + 1;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N, N);
  Eigen::VectorXd b(N);
  int row = 0;
  for (int r = 0; r < static_cast<int>(at_start.size()); ++r, ++row) {
    for (int i = 0; i < N; ++i) A(row, i) = monomial_derivative(i, r, 0.0);
    b(row) = at_start[r];
  }
  for (int r = 0; r < static_cast<int>(at_end.size()); ++r, ++row) {
    for (int i = 0; i < N; ++i) A(row, i) = monomial_derivative(i, r, T);
    b(row) = at_end[r];
  }
  return A.fullPivLu().solve(b);
}

}  // namespace gantry::testing
