#include "gantry/extrema.hpp"

#include <cmath>

namespace gantry {

ValueRange segment_range(const Trajectory& traj, int segment, int axis, Derivative d) {
  const int order = static_cast<int>(d);
  const double T = traj.segment_duration(segment);
  double dc[poly::kCoefficients];
  const int deg =
      poly::derivative(traj.coefficients(segment, axis), traj.degree(segment), order, dc);
  ValueRange out;
  out.min_time = out.max_time = traj.knot(segment);
  if (deg < 0) return out;  // the derivative is identically zero
  const poly::Range r = poly::range_on_unit_interval(dc, deg);
  // d^r/dt^r = T^-r d^r/dtau^r: scale the values, map tau back to absolute time.
  double scale = 1.0;  // T^-order, without pow (a tenth of a planner's final check)
  for (int i = 0; i < order; ++i) scale /= T;
  out.min = r.min * scale;
  out.max = r.max * scale;
  out.min_time = traj.knot(segment) + r.min_at * T;
  out.max_time = traj.knot(segment) + r.max_at * T;
  return out;
}

ValueRange trajectory_range(const Trajectory& traj, int axis, Derivative d) {
  ValueRange acc;
  for (int k = 0; k < traj.segments(); ++k) {
    const ValueRange r = segment_range(traj, k, axis, d);
    if (k == 0 || r.min < acc.min) {
      acc.min = r.min;
      acc.min_time = r.min_time;
    }
    if (k == 0 || r.max > acc.max) {
      acc.max = r.max;
      acc.max_time = r.max_time;
    }
  }
  return acc;
}

std::vector<AxisExtrema> extrema(const Trajectory& traj) {
  std::vector<AxisExtrema> out(traj.axes());
  for (int axis = 0; axis < traj.axes(); ++axis) {
    out[axis].velocity = trajectory_range(traj, axis, Derivative::kVelocity);
    out[axis].acceleration = trajectory_range(traj, axis, Derivative::kAcceleration);
    out[axis].jerk = trajectory_range(traj, axis, Derivative::kJerk);
  }
  return out;
}

}  // namespace gantry
