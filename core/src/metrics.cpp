#include "gantry/metrics.hpp"

#include <algorithm>
#include <cmath>

#include "gantry/extrema.hpp"

namespace gantry {

double segment_jerk_integral(const Trajectory& traj, int segment, int axis) {
  double q[poly::kCoefficients];
  const int deg = poly::derivative(traj.coefficients(segment, axis), traj.degree(segment), 3, q);
  if (deg < 0) return 0.0;
  // j(t) = q(tau) / T^3 and dt = T dtau, so the integral is (1 / T^5) * integral of q^2 dtau.
  const double T = traj.segment_duration(segment);
  const double T2 = T * T;
  return poly::integral_of_square(q, deg) / (T2 * T2 * T);
}

Metrics compute_metrics(const Trajectory& traj) { return compute_metrics(traj, extrema(traj)); }

Metrics compute_metrics(const Trajectory& traj, const std::vector<AxisExtrema>& ex) {
  Metrics m;
  m.duration = traj.duration();
  const int axes = traj.axes();
  m.peak_velocity.resize(axes);
  m.peak_acceleration.resize(axes);
  m.peak_jerk.resize(axes);
  m.jerk_integral.assign(axes, 0.0);
  for (int axis = 0; axis < axes; ++axis) {
    const AxisExtrema& e = ex[axis];
    m.peak_velocity[axis] = std::max(std::fabs(e.velocity.min), std::fabs(e.velocity.max));
    m.peak_acceleration[axis] =
        std::max(std::fabs(e.acceleration.min), std::fabs(e.acceleration.max));
    m.peak_jerk[axis] = std::max(std::fabs(e.jerk.min), std::fabs(e.jerk.max));
    for (int k = 0; k < traj.segments(); ++k)
      m.jerk_integral[axis] += segment_jerk_integral(traj, k, axis);
    m.jerk_integral_total += m.jerk_integral[axis];
  }
  return m;
}

}  // namespace gantry
