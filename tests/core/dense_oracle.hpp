#pragma once
// Test oracle: the same interpolation problem written independently of core/src/interpolation.cpp,
// as one dense linear system in raw-time monomial coefficients (segment k: sum b_i (t - t_k)^i),
// with the conditions listed from the table in MATH.md and solved by a full-pivoting dense LU.
// O(n^3) and worse conditioned: for tests only.

#include <Eigen/Dense>
#include <vector>

#include "gantry/interpolation.hpp"

namespace gantry::testing {

struct DenseTrajectory {
  std::vector<double> knots;                  // n + 1
  std::vector<int> degrees;                   // n
  std::vector<Eigen::MatrixXd> coefficients;  // per segment: (degree + 1) x axes, raw time
  // r-th derivative of axis `axis` at time t.
  double derivative(int axis, double t, int r) const;
  int segment_at(double t) const;
};

DenseTrajectory dense_interpolate(const InterpolationInput& in);

// Raw-time coefficients (b_i of t^i) of a single polynomial of `degree` on [0, T] meeting the
// given derivative values at t = 0 (orders 0..size-1 of `at_start`) and t = T (likewise `at_end`).
Eigen::VectorXd hermite_fit(int degree, double T, const std::vector<double>& at_start,
                            const std::vector<double>& at_end);

}  // namespace gantry::testing
