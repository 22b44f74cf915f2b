#pragma once
// Random asymmetric per-axis limits for the planner's sweeps (planner_test, windowed_test).

#include "gantry/planner.hpp"

namespace gantry::testing {

// `uni(lo, hi)` draws uniformly from [lo, hi); the draws come in a fixed order, so a sweep is
// reproducible from its generator's seed.
template <class Uniform>
Limits random_asymmetric_limits(int axes, Uniform&& uni) {
  Limits limits;
  limits.axes.resize(axes);
  for (AxisLimits& l : limits.axes) {
    l.v_max = uni(50, 400);
    l.v_min = -uni(50, 400);
    l.a_max = uni(500, 5000);
    l.a_min = -uni(500, 5000);
    l.j_max = uni(500, 20000);
    l.j_min = -uni(500, 20000);
  }
  return limits;
}

}  // namespace gantry::testing
