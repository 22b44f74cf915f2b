#pragma once
// Small fixed-size polynomials in normalised time tau in [0, 1]; coefficients lowest degree first.
// Everything here works on stack arrays: no allocation, so it is usable from any thread.

#include <array>

namespace gantry::poly {

inline constexpr int kMaxDegree = 5;
inline constexpr int kCoefficients = kMaxDegree + 1;
using Coefficients = std::array<double, kCoefficients>;

// Value of c[0] + c[1] x + ... + c[deg] x^deg (Horner).
inline double evaluate(const double* c, int deg, double x) {
  double r = c[deg];
  for (int i = deg - 1; i >= 0; --i) r = r * x + c[i];
  return r;
}

// Coefficients of the r-th derivative with respect to x; returns its degree (-1 for the zero
// polynomial, when r > deg).
int derivative(const double* c, int deg, int r, double* out);

// Real roots of the polynomial in the closed interval [0, 1], ascending, without duplicates.
// deg <= kMaxDegree. Returns how many were written to `roots` (at most deg).
int roots_in_unit_interval(const double* c, int deg, double* roots);

struct Range {
  double min = 0.0;
  double max = 0.0;
  double min_at = 0.0;  // tau of the minimum
  double max_at = 0.0;  // tau of the maximum
};

// Exact minimum and maximum of the polynomial over [0, 1]: the ends and the real roots of its
// derivative are the only candidates.
Range range_on_unit_interval(const double* c, int deg);

// Ranges over [0, 1] of the first three derivatives of c (degree <= kMaxDegree): out[r - 1] is
// range_on_unit_interval of derivative(c, deg, r), to rounding, with the work shared: the
// critical points of each derivative are the roots of the next, found once. What the planner
// evaluates for every segment and axis of every trial timing.
void derivative_ranges(const double* c, int deg, Range out[3]);

// Integral over [0, 1] of the square of the polynomial.
double integral_of_square(const double* c, int deg);

}  // namespace gantry::poly
