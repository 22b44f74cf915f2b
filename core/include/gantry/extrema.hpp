#pragma once
// Exact extreme values of velocity, acceleration and jerk, found from the roots of the next
// derivative on each segment rather than by sampling: a sampled peak can miss the true one by an
// amount that depends on the sample period, and the limits are hard.

#include <vector>

#include "gantry/trajectory.hpp"

namespace gantry {

enum class Derivative { kPosition = 0, kVelocity = 1, kAcceleration = 2, kJerk = 3 };

struct ValueRange {
  double min = 0.0;
  double max = 0.0;
  double min_time = 0.0;  // absolute time of the minimum [s]
  double max_time = 0.0;  // absolute time of the maximum [s]
};

// Exact range of one derivative of one axis on segment k.
ValueRange segment_range(const Trajectory& traj, int segment, int axis, Derivative d);

struct AxisExtrema {
  ValueRange velocity, acceleration, jerk;
};

// Exact ranges over the whole trajectory, one entry per axis.
std::vector<AxisExtrema> extrema(const Trajectory& traj);

// Exact range of one derivative (or of the position) of one axis over the whole trajectory.
ValueRange trajectory_range(const Trajectory& traj, int axis, Derivative d);

}  // namespace gantry
