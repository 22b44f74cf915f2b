#include "gantry/polynomial.hpp"

#include <algorithm>
#include <cmath>

namespace gantry::poly {

int derivative(const double* c, int deg, int r, double* out) {
  if (r > deg) return -1;
  for (int i = r; i <= deg; ++i) {
    double f = 1.0;
    for (int m = 0; m < r; ++m) f *= static_cast<double>(i - m);
    out[i - r] = f * c[i];
  }
  return deg - r;
}

namespace {

// Degree after dropping leading coefficients that cannot change the value on [0, 1] by more than
// rounding does; keeps the root finders away from spurious huge roots.
int effective_degree(const double* c, int deg) {
  double scale = 0.0;
  for (int i = 0; i <= deg; ++i) scale += std::fabs(c[i]);
  while (deg > 0 && std::fabs(c[deg]) <= 1e-15 * scale) --deg;
  return deg;
}

// Refines a root of a polynomial that changes sign on [lo, hi] (or vanishes at an end) by
// Newton steps kept inside a shrinking bracket: as fast as Newton, as safe as bisection.
double refine_root(const double* c, const double* dc, int deg, double lo, double hi) {
  double flo = evaluate(c, deg, lo);
  if (flo == 0.0) return lo;
  double fhi = evaluate(c, deg, hi);
  if (fhi == 0.0) return hi;
  double x = 0.5 * (lo + hi);
  for (int it = 0; it < 100; ++it) {
    const double fx = evaluate(c, deg, x);
    if (fx == 0.0) return x;
    if ((fx < 0.0) == (flo < 0.0)) {
      lo = x;
      flo = fx;
    } else {
      hi = x;
    }
    const double d = evaluate(dc, deg - 1, x);
    double next = (d != 0.0) ? x - fx / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::fabs(next - x) <= 4e-16 * std::max(1.0, std::fabs(x)) || hi - lo <= 1e-16) {
      return next;
    }
    x = next;
  }
  return x;
}

// Adds x to the roots found so far (if in [0, 1], finite and not already there).
void push_root(double x, double* roots, int& count) {
  if (x < 0.0 || x > 1.0 || !std::isfinite(x)) return;
  for (int i = 0; i < count; ++i) {
    if (std::fabs(roots[i] - x) <= 1e-14) return;
  }
  roots[count++] = x;
}

// The roots of c (degree deg >= 3) given the roots `crit` of its derivative dc: the critical
// points split [0, 1] into intervals on which c is monotone; each holds at most one root, found
// by a bracketed Newton iteration.
int roots_between_critical_points(const double* c, int deg, const double* dc, const double* crit,
                                  int nc, double* roots) {
  int count = 0;
  double edges[kMaxDegree + 2];
  int ne = 0;
  edges[ne++] = 0.0;
  for (int i = 0; i < nc; ++i) {
    if (crit[i] > 0.0 && crit[i] < 1.0) edges[ne++] = crit[i];
  }
  edges[ne++] = 1.0;
  for (int i = 0; i + 1 < ne; ++i) {
    const double lo = edges[i], hi = edges[i + 1];
    const double flo = evaluate(c, deg, lo), fhi = evaluate(c, deg, hi);
    if (flo == 0.0) push_root(lo, roots, count);
    if (fhi == 0.0) push_root(hi, roots, count);
    if ((flo < 0.0 && fhi > 0.0) || (flo > 0.0 && fhi < 0.0)) {
      push_root(refine_root(c, dc, deg, lo, hi), roots, count);
    }
  }
  std::sort(roots, roots + count);
  return count;
}

// Minimum and maximum of c over [0, 1] from its values at the ends and at the given critical
// points (roots of its derivative within [0, 1]).
Range range_from_critical_points(const double* c, int deg, const double* crit, int nc) {
  Range r;
  const double f0 = evaluate(c, deg, 0.0), f1 = evaluate(c, deg, 1.0);
  r.min = r.max = f0;
  auto consider = [&](double x, double f) {
    if (f < r.min) {
      r.min = f;
      r.min_at = x;
    }
    if (f > r.max) {
      r.max = f;
      r.max_at = x;
    }
  };
  consider(1.0, f1);
  for (int i = 0; i < nc; ++i) consider(crit[i], evaluate(c, deg, crit[i]));
  return r;
}

}  // namespace

int roots_in_unit_interval(const double* c, int deg, double* roots) {
  deg = effective_degree(c, deg);
  int count = 0;
  auto push = [&](double x) { push_root(x, roots, count); };
  if (deg <= 0) return 0;
  if (deg == 1) {
    push(-c[0] / c[1]);
  } else if (deg == 2) {
    // Numerically stable form of the quadratic formula (no cancellation in q).
    const double a = c[2], b = c[1], cc = c[0];
    const double disc = b * b - 4.0 * a * cc;
    if (disc >= 0.0) {
      const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
      if (q != 0.0) {
        push(q / a);
        push(cc / q);
      } else {
        push(0.0);  // b == 0 and c == 0: double root at zero
      }
    }
  } else {
    double dc[kCoefficients];
    derivative(c, deg, 1, dc);
    double crit[kMaxDegree];
    const int nc = roots_in_unit_interval(dc, deg - 1, crit);
    return roots_between_critical_points(c, deg, dc, crit, nc, roots);
  }
  std::sort(roots, roots + count);
  return count;
}

Range range_on_unit_interval(const double* c, int deg) {
  double crit[kMaxDegree];
  int nc = 0;
  if (deg >= 2) {
    double dc[kCoefficients];
    derivative(c, deg, 1, dc);
    nc = roots_in_unit_interval(dc, deg - 1, crit);
  }
  return range_from_critical_points(c, deg, crit, nc);
}

void derivative_ranges(const double* c, int deg, Range out[3]) {
  // d[r]: derivative r of c, computed from c directly (as derivative(c, deg, r) is).
  double d[5][kCoefficients];
  int dd[5];
  for (int r = 1; r <= 4; ++r) dd[r] = derivative(c, deg, r, d[r]);
  // From the jerk down: the critical points of derivative r are the roots of derivative r + 1,
  // and those of derivative 2 (a cubic at most) come from the roots of derivative 3 found for
  // the range of derivative 2.
  double crit[5][kMaxDegree];
  int nc[5] = {0, 0, 0, 0, 0};
  for (int r = 3; r >= 1; --r) {
    out[r - 1] = Range{};
    if (dd[r] < 0) continue;  // identically zero
    if (dd[r] >= 2) {
      const int q = dd[r + 1];
      if (q >= 3 && r + 1 <= 3 && effective_degree(d[r + 1], q) == q &&
          effective_degree(d[r + 2], q - 1) == q - 1) {
        nc[r + 1] = roots_between_critical_points(d[r + 1], q, d[r + 2], crit[r + 2], nc[r + 2],
                                                  crit[r + 1]);
      } else {
        nc[r + 1] = roots_in_unit_interval(d[r + 1], q, crit[r + 1]);
      }
    }
    out[r - 1] = range_from_critical_points(d[r], dd[r], crit[r + 1], nc[r + 1]);
  }
}

double integral_of_square(const double* c, int deg) {
  double s = 0.0;
  for (int i = 0; i <= deg; ++i) {
    for (int k = 0; k <= deg; ++k) s += c[i] * c[k] / static_cast<double>(i + k + 1);
  }
  return s;
}

}  // namespace gantry::poly
