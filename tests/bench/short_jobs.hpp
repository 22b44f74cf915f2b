#pragma once
// The random short jobs the planner benchmarks judge kAuto's windowed search on: rest-to-rest
// jobs of 8-24 via points on 1-3 axes in a 600 x 400 x 200 mm workspace, with random asymmetric
// limits per axis and direction (v 50-400 mm/s, a 500-5000 mm/s^2, j 500-20000 mm/s^3). One
// generator, so that every table of `planner_bench` that says "random short jobs" means the same
// jobs.

#include <Eigen/Core>
#include <random>

#include "gantry/planner.hpp"

namespace gantry::bench {

struct ShortJob {
  Eigen::MatrixXd via;
  Limits limits;
};

// The next job of the sequence; the tables seed `rng` with kShortJobsSeed.
inline ShortJob random_short_job(std::mt19937& rng) {
  const auto uni = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  const int points = 8 + static_cast<int>(rng() % 17);
  const int axes = 1 + static_cast<int>(rng() % 3);
  ShortJob job;
  job.via.resize(points, axes);
  for (int r = 0; r < points; ++r) {
    for (int a = 0; a < axes; ++a) job.via(r, a) = uni(0, a == 0 ? 600 : (a == 1 ? 400 : 200));
  }
  job.limits.axes.resize(axes);
  for (AxisLimits& l : job.limits.axes) {
    l = {-uni(50, 400),  uni(50, 400),     -uni(500, 5000),
         uni(500, 5000), -uni(500, 20000), uni(500, 20000)};
  }
  return job;
}

inline constexpr unsigned kShortJobsSeed = 20261216;

}  // namespace gantry::bench
