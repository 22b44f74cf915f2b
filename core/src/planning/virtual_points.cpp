// The starting shape of a job, and the virtual via points of short jobs.

#include <algorithm>
#include <cmath>

#include "plan_job.hpp"

namespace gantry::planning {

std::vector<double> initial_durations(const Eigen::MatrixXd& via, const Limits& limits) {
  const int n = static_cast<int>(via.rows()) - 1;
  std::vector<double> T(n, 0.0);
  for (int k = 0; k < n; ++k) {
    for (int a = 0; a < static_cast<int>(via.cols()); ++a) {
      const AxisLimits& l = limits.axes[a];
      const double d = std::fabs(via(k + 1, a) - via(k, a));
      const double v = std::min(l.v_max, -l.v_min), acc = std::min(l.a_max, -l.a_min),
                   j = std::min(l.j_max, -l.j_min);
      T[k] = std::max({T[k], d / v, 2.0 * std::sqrt(d / acc), 2.0 * std::cbrt(d / j)});
    }
  }
  fill_resting_segments(T);
  return T;
}

void fill_resting_segments(std::vector<double>& T) {
  double sum = 0.0;
  int moving = 0;
  for (double t : T) {
    if (t > 0.0) {
      sum += t;
      ++moving;
    }
  }
  // A segment that does not move still needs time to turn around in; give it a share.
  const double fill = moving > 0 ? 0.25 * sum / moving : 1.0;
  for (double& t : T) t = std::max(t, fill);
}

Eigen::MatrixXd insert_virtual_points(const Eigen::MatrixXd& via, int count,
                                      std::vector<int>& virtual_rows) {
  const int n = static_cast<int>(via.rows()) - 1;
  std::vector<int> per(n, 0);
  std::vector<double> chord(n);
  for (int k = 0; k < n; ++k) chord[k] = (via.row(k + 1) - via.row(k)).norm();
  for (int i = 0; i < count; ++i) {
    int best = 0;
    for (int k = 1; k < n; ++k) {
      if (chord[k] / (per[k] + 1) > chord[best] / (per[best] + 1)) best = k;
    }
    ++per[best];
  }
  Eigen::MatrixXd out(via.rows() + count, via.cols());
  virtual_rows.clear();
  int row = 0;
  for (int k = 0; k < n; ++k) {
    out.row(row++) = via.row(k);
    for (int i = 1; i <= per[k]; ++i) {
      const double s = static_cast<double>(i) / (per[k] + 1);
      virtual_rows.push_back(row);
      out.row(row++) = (1.0 - s) * via.row(k) + s * via.row(k + 1);
    }
  }
  out.row(row) = via.row(n);
  return out;
}

bool is_rest(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration, &s.jerk}) {
    for (double x : *v) {
      if (x != 0.0) return false;
    }
  }
  return true;
}

}  // namespace gantry::planning
