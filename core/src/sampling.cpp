#include "gantry/sampling.hpp"

#include <cmath>

namespace gantry {

namespace {
// Grid points closer than this (relative to the period) to the end count as the end, so that a
// duration of 1.0 s at 1 ms does not produce a 1001st sample 1e-13 s after the 1000th.
constexpr double kGridTolerance = 1e-9;
}  // namespace

std::size_t sample_count(double duration, double period) {
  if (!(duration > 0.0) || !(period > 0.0)) return 1;
  const double steps = duration / period;
  const double whole = std::floor(steps + kGridTolerance);
  const bool on_grid = std::fabs(steps - whole) <= kGridTolerance;
  return static_cast<std::size_t>(whole) + (on_grid ? 1 : 2);
}

double sample_time(std::size_t i, double duration, double period) {
  if (i + 1 >= sample_count(duration, period)) return duration;
  return static_cast<double>(i) * period;
}

std::size_t sample(const Trajectory& traj, double period, std::size_t first,
                   std::span<double> rows) {
  const int axes = traj.axes();
  const std::size_t stride = sample_stride(axes);
  const std::size_t total = sample_count(traj.duration(), period);
  std::size_t written = 0;
  int hint = 0;
  for (std::size_t i = first; i < total && (written + 1) * stride <= rows.size(); ++i, ++written) {
    const double t = sample_time(i, traj.duration(), period);
    hint = traj.segment_at(t, hint);
    double* row = rows.data() + written * stride;
    row[0] = t;
    for (int axis = 0; axis < axes; ++axis) {
      const AxisState s = traj.state_in(hint, axis, t);
      row[1 + 4 * axis] = s.p;
      row[2 + 4 * axis] = s.v;
      row[3 + 4 * axis] = s.a;
      row[4 + 4 * axis] = s.j;
    }
  }
  return written;
}

}  // namespace gantry
