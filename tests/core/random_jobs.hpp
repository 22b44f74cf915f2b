#pragma once
// Reproducible random interpolation jobs for property tests.

#include <random>

#include "gantry/interpolation.hpp"

namespace gantry::testing {

struct JobShape {
  int min_points = 2;
  int max_points = 12;
  int axes = 3;
  double position_range = 500.0;  // coordinates in [-range, range] mm
  double min_duration = 0.05, max_duration = 2.0;
  bool random_boundary = true;  // random v, a (and j where the method imposes it) at both ends
};

inline InterpolationInput random_job(Method m, std::mt19937_64& rng, const JobShape& shape = {}) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> dur(shape.min_duration, shape.max_duration);
  const int lo = std::max(shape.min_points, min_via_points(m));
  std::uniform_int_distribution<int> count(lo, std::max(lo, shape.max_points));
  InterpolationInput in;
  in.method = m;
  const int points = count(rng);
  in.via_points.resize(points, shape.axes);
  for (int i = 0; i < points; ++i)
    for (int a = 0; a < shape.axes; ++a) in.via_points(i, a) = shape.position_range * unit(rng);
  for (int k = 0; k + 1 < points; ++k) in.durations.push_back(dur(rng));
  if (shape.random_boundary) {
    auto fill = [&](std::vector<double>& v, double scale) {
      v.resize(shape.axes);
      for (double& x : v) x = scale * unit(rng);
    };
    fill(in.start.velocity, 200.0);
    fill(in.start.acceleration, 1000.0);
    fill(in.end.velocity, 200.0);
    fill(in.end.acceleration, 1000.0);
    if (can_impose_start_jerk(m)) fill(in.start.jerk, 2000.0);
    if (can_impose_end_jerk(m)) fill(in.end.jerk, 2000.0);
  }
  return in;
}

}  // namespace gantry::testing
