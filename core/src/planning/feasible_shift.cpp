// The common-scale search: how much longer (or shorter) every segment must be for x to be
// feasible.

#include <algorithm>
#include <cmath>
#include <limits>

#include "optimiser.hpp"

namespace gantry::planning {

// Smallest common shift c of the log-durations making x feasible. With non-zero boundary
// values feasibility is not monotone in c: too short breaks the limits, and so does too long
// (a boundary acceleration or jerk held over a long segment overshoots), so the search scans
// both ways from the tight-scale guess, then bisects down to the shortest feasible shift.
// Returns false when no scanned shift is feasible; x is then the least violating one.
bool Optimiser::feasible_shift(std::vector<double>& x) {
  const int n = p_.segments();
  auto shifted = [&](double c) {
    std::vector<double> y = x;
    for (int k = 0; k < n; ++k) y[k] = std::clamp(y[k] + c, p_.lower_bound(k), p_.upper_bound(k));
    return y;
  };
  double violation = 0.0;
  auto feasible_at = [&](double c, bool& ok) {
    ok = evaluate(shifted(c), nullptr);
    violation = p_.tight_scale() - 1.0;
    return ok && violation <= kFeasibleMargin;
  };
  if (!evaluate(x, nullptr)) return false;
  // The tight scale is the exact answer for a rest-to-rest job and a fair guess otherwise.
  const double scale0 = p_.tight_scale();
  const double guess = scale0 > 0.0 && std::isfinite(scale0) ? std::log(scale0) : 0.0;
  bool ok = true;
  double found = 0.0, least = std::numeric_limits<double>::infinity(), least_c = guess;
  bool have = false;
  for (int i = 0; i <= 40 && !have; ++i) {
    // guess, +0.25, -0.25, +0.5, -0.5, ... out to +-5 (a factor e^5 either way)
    const double c = guess + (i % 2 == 1 ? 1.0 : -1.0) * 0.25 * ((i + 1) / 2);
    if (feasible_at(c, ok)) {
      found = c;
      have = true;
    } else if (violation < least) {
      least = violation;
      least_c = c;
    }
    if (!ok) return false;
  }
  if (!have) {
    // The feasible window can be narrower than the scan's step (boundary values close to
    // what the limits allow): minimise the violation along c by golden section around the
    // least violating scanned shift.
    const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
    double a = least_c - 0.25, b = least_c + 0.25;
    double c1 = b - gr * (b - a), c2 = a + gr * (b - a);
    double f1 = 0.0, f2 = 0.0;
    if (feasible_at(c1, ok)) have = true, found = c1;
    f1 = violation;
    if (!have && ok && feasible_at(c2, ok)) have = true, found = c2;
    f2 = violation;
    for (int it = 0; it < 30 && !have && ok; ++it) {
      if (f1 < f2) {
        b = c2;
        c2 = c1;
        f2 = f1;
        c1 = b - gr * (b - a);
        if (feasible_at(c1, ok)) have = true, found = c1;
        f1 = violation;
        if (f1 < least) least = f1, least_c = c1;
      } else {
        a = c1;
        c1 = c2;
        f1 = f2;
        c2 = a + gr * (b - a);
        if (feasible_at(c2, ok)) have = true, found = c2;
        f2 = violation;
        if (f2 < least) least = f2, least_c = c2;
      }
    }
    if (!ok) return false;
  }
  if (!have) {
    x = shifted(least_c);
    return false;
  }
  // Walk down while still feasible, then bisect the last step.
  double hi = found, lo = found - 0.25;
  while (feasible_at(lo, ok)) {
    hi = lo;
    lo -= 0.25;
    if (hi < guess - 8.0) break;
  }
  if (!ok) return false;
  while (hi - lo > 1e-9) {
    const double mid = 0.5 * (lo + hi);
    if (feasible_at(mid, ok)) {
      hi = mid;
    } else {
      lo = mid;
    }
    if (!ok) break;
  }
  x = shifted(hi);
  return true;
}

}  // namespace gantry::planning
