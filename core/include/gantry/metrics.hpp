#pragma once
// The figures of merit of a plan, as the paper reports them (its Figures 6 and 7).

#include <vector>

#include "gantry/extrema.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

struct Metrics {
  double duration = 0.0;                  // total time [s]
  std::vector<double> peak_velocity;      // max |v| per axis [mm/s]
  std::vector<double> peak_acceleration;  // max |a| per axis [mm/s^2]
  std::vector<double> peak_jerk;          // max |j| per axis [mm/s^3]
  std::vector<double> jerk_integral;      // integral of j(t)^2 dt per axis [mm^2/s^5]
  double jerk_integral_total = 0.0;       // sum over axes
};

Metrics compute_metrics(const Trajectory& traj);
// The same from the trajectory's extrema (extrema.hpp) when the caller has them already.
Metrics compute_metrics(const Trajectory& traj, const std::vector<AxisExtrema>& extrema);

// Integral of the squared jerk of one axis over segment k, in closed form.
double segment_jerk_integral(const Trajectory& traj, int segment, int axis);

}  // namespace gantry
