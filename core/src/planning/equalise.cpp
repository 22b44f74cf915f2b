// Phase 1 (rest-to-rest jobs only): segment equalisation.

#include <algorithm>
#include <cmath>

#include "optimiser.hpp"

namespace gantry::planning {

// Proposes to shorten every segment by how much slacker its own peaks are than the tightest
// segment's, and keeps a proposal only if the scaled total time drops (halving the step
// otherwise), so it can never make the plan worse. It works well for 434, whose cubic inner
// segments are a stable spline; for the quartic C3 inner segments of 445 / 545 / 5455 it rarely
// finds a descent (see docs/planning.md). One interpolation per step. With `least_gain` > 0 it
// stops after the first accepted step that shortens the scaled time by less than that fraction:
// where SLSQP follows, the slow tail of equalisation (on the global 5455 of pick-and-place, 60
// steps each gaining less than the one before) is what SLSQP does in a few iterates.
std::vector<double> Optimiser::equalise(std::vector<double> x, int steps, double least_gain) {
  const int n = p_.segments();
  if (!evaluate(x, nullptr)) return x;
  double f = p_.tight_scale() * p_.total_time(x);
  std::vector<double> dir(n), y;
  double alpha = 0.6;
  for (int it = 0; it < steps && alpha > 1e-2; ++it) {
    const double lambda = p_.tight_scale();
    if (!(lambda > 0.0) || !std::isfinite(f)) break;
    double largest = 0.0;
    for (int k = 0; k < n; ++k) {
      const double rho = p_.segment_ratio(k);
      dir[k] = std::clamp(rho > 0.0 ? std::log(rho / lambda) : -1.0, -1.0, 0.0);
      largest = std::max(largest, -dir[k]);
    }
    if (largest < 1e-6) break;
    for (int k = 0; k < n; ++k) x[k] += std::log(lambda);
    bool accepted = false;
    while (alpha > 1e-2) {
      y = x;
      for (int k = 0; k < n; ++k) {
        y[k] = std::clamp(y[k] + alpha * dir[k], p_.lower_bound(k), p_.upper_bound(k));
      }
      if (!evaluate(y, nullptr)) return x;
      const double fy = p_.tight_scale() * p_.total_time(y);
      if (fy < f) {
        const bool small = f - fy < least_gain * f;
        f = fy;
        x = y;
        if (small) return x;
        alpha = std::min(1.0, 1.5 * alpha);
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted) break;
  }
  return x;
}

}  // namespace gantry::planning
