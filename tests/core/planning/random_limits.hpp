#pragma once
// Random asymmetric per-axis limits for the planner's sweeps (planner_test, windowed_test), and
// for the point-to-point tests limits whose dimensionless ratios span six decades with
// displacements from a micrometre to a metre (s_curve_test, point_to_point_test).

#include <cmath>
#include <random>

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

struct RandomLimits {
  std::mt19937 rng;
  explicit RandomLimits(unsigned seed) : rng(seed) {}
  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
  double logu(double lo, double hi) { return std::exp(uni(std::log(lo), std::log(hi))); }
  // Asymmetric limits whose ratios (V J / A^2, J / A) span 1e-3 ... 1e3.
  AxisLimits limits() {
    const double a = logu(100, 1e5), j = a * logu(1, 1e3);
    const double v = logu(1e-3, 1e3) * a * a / j;
    return {-v * logu(0.3, 3), v, -a * logu(0.3, 3), a, -j * logu(0.3, 3), j};
  }
  // A displacement from a micrometre to a metre, either sign.
  double distance() { return (uni(0, 1) < 0.5 ? -1.0 : 1.0) * logu(1e-3, 1e3); }
};

}  // namespace gantry::testing
