// The limits themselves, and the exact check of a trajectory against them.

#include <cmath>
#include <string>

#include "gantry/extrema.hpp"
#include "gantry/planner.hpp"
#include "quantities.hpp"

namespace gantry {

using planning::fmt;
using planning::limits_of;
using planning::quantity_name;
using planning::quantity_symbol;
using planning::quantity_unit;

Limits Limits::symmetric(int axes, double v, double a, double j) {
  Limits l;
  l.axes.assign(axes > 0 ? axes : 0, AxisLimits{-v, v, -a, a, -j, j});
  return l;
}

Status validate_limits(const Limits& limits, int axes) {
  if (static_cast<int>(limits.axes.size()) != axes) {
    return {ErrorCode::kDimensionMismatch, "limits are given for " +
                                               std::to_string(limits.axes.size()) +
                                               " axes, the job has " + std::to_string(axes)};
  }
  for (int a = 0; a < axes; ++a) {
    for (int r = 1; r <= 3; ++r) {
      double lo, hi;
      limits_of(limits.axes[a], r, lo, hi);
      if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < 0.0) || !(hi > 0.0)) {
        return {ErrorCode::kBadLimits, std::string(quantity_name(r)) + " limits of axis " +
                                           axis_name(a) + " are [" + fmt(lo) + ", " + fmt(hi) +
                                           "] " + quantity_unit(r) +
                                           "; they must be finite with min < 0 < max"};
      }
    }
  }
  return {};
}

Status check_limits(const Trajectory& traj, const Limits& limits, double relative_tolerance) {
  if (static_cast<int>(limits.axes.size()) != traj.axes()) {
    return {ErrorCode::kDimensionMismatch,
            "limits are given for " + std::to_string(limits.axes.size()) +
                " axes, the trajectory has " + std::to_string(traj.axes())};
  }
  const auto ex = extrema(traj);
  const double f = 1.0 + relative_tolerance;
  for (int a = 0; a < traj.axes(); ++a) {
    const ValueRange* ranges[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
    for (int r = 1; r <= 3; ++r) {
      double lo, hi;
      limits_of(limits.axes[a], r, lo, hi);
      const ValueRange& vr = *ranges[r - 1];
      const bool over = vr.max > hi * f, under = vr.min < lo * f;
      if (over || under) {
        return {ErrorCode::kInfeasible,
                "axis " + axis_name(a) + " " + quantity_name(r) + " peaks at " +
                    fmt(over ? vr.max : vr.min) + " " + quantity_unit(r) +
                    " at t = " + fmt(over ? vr.max_time : vr.min_time) + " s, beyond its limit " +
                    quantity_symbol(r) + (over ? "_max = " : "_min = ") + fmt(over ? hi : lo) +
                    " " + quantity_unit(r)};
      }
    }
  }
  return {};
}

}  // namespace gantry
