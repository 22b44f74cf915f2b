#include "gantry/trajectory.hpp"

#include <algorithm>
#include <cassert>

namespace gantry {

void Trajectory::reset(int axes, std::span<const double> durations, std::span<const int> degrees) {
  assert(durations.size() == degrees.size());
  axes_ = axes;
  durations_.assign(durations.begin(), durations.end());
  degrees_.assign(degrees.begin(), degrees.end());
  knots_.resize(durations.size() + 1);
  knots_[0] = 0.0;
  // Kahan summation: knot times of 10^5 short segments must not drift from the sum of durations.
  double sum = 0.0, carry = 0.0;
  for (std::size_t k = 0; k < durations.size(); ++k) {
    const double y = durations[k] - carry;
    const double t = sum + y;
    carry = (t - sum) - y;
    sum = t;
    knots_[k + 1] = sum;
  }
  coefficients_.assign(durations.size() * static_cast<std::size_t>(axes) * poly::kCoefficients,
                       0.0);
}

int Trajectory::segment_at(double t) const {
  const int n = segments();
  if (n <= 1 || t <= knots_[1]) return 0;
  if (t >= knots_[n - 1]) return n - 1;
  // First knot strictly greater than t, minus one: a time exactly on a knot belongs to the
  // segment that starts there.
  const auto it = std::upper_bound(knots_.begin(), knots_.end(), t);
  return static_cast<int>(it - knots_.begin()) - 1;
}

int Trajectory::segment_at(double t, int hint) const {
  const int n = segments();
  int k = std::clamp(hint, 0, n - 1);
  if (t < knots_[k]) return segment_at(t);
  for (int steps = 0; steps < 8; ++steps) {
    if (k == n - 1 || t < knots_[k + 1]) return k;
    ++k;
  }
  return segment_at(t);
}

AxisState Trajectory::state_in(int k, int axis, double t) const {
  const double T = durations_[k];
  const double tau = std::clamp((t - knots_[k]) / T, 0.0, 1.0);
  const double* c = coefficients(k, axis);
  const int deg = degrees_[k];
  // One pass of Horner for all five values (the polynomial and its first four derivatives).
  double d[5] = {c[deg], 0.0, 0.0, 0.0, 0.0};
  for (int i = deg - 1; i >= 0; --i) {
    for (int r = 4; r >= 1; --r) d[r] = d[r] * tau + d[r - 1];
    d[0] = d[0] * tau + c[i];
  }
  // d[r] holds the r-th Taylor coefficient, i.e. (d^r/dtau^r) / r!.
  const double inv = 1.0 / T;
  AxisState s;
  s.p = d[0];
  s.v = d[1] * inv;
  s.a = 2.0 * d[2] * inv * inv;
  s.j = 6.0 * d[3] * inv * inv * inv;
  s.s = 24.0 * d[4] * inv * inv * inv * inv;
  return s;
}

}  // namespace gantry
