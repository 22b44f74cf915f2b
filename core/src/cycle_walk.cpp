#include "gantry/cycle_walk.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "gantry/sampling.hpp"

namespace gantry {

int cycle_kind(const Plan& plan, int c) {
  const int kinds = static_cast<int>(plan.cycle_kinds.size());
  if (c <= 0) return 0;
  if (c >= plan.cycles - 1) return kinds - 1;
  return std::min(1, kinds - 1);
}

double cycle_start(const Plan& plan, int c) {
  if (c <= 0) return 0.0;
  const double first = plan.cycle_kinds.front().duration();
  const double middle = plan.cycle_kinds[cycle_kind(plan, 1)].duration();
  return first + static_cast<double>(c - 1) * middle;
}

double cycles_duration(const Plan& plan) {
  return cycle_start(plan, plan.cycles - 1) + plan.cycle_kinds.back().duration();
}

CyclePosition cycle_at(const Plan& plan, double t) {
  const int last = plan.cycles - 1;
  const double first = plan.cycle_kinds.front().duration();
  int c = 0;
  if (last > 0 && t >= first) {
    const double middle = plan.cycle_kinds[cycle_kind(plan, 1)].duration();
    const double k = last > 1 ? std::floor((t - first) / middle) : 0.0;
    c = 1 + static_cast<int>(std::clamp(k, 0.0, static_cast<double>(last - 1)));
  }
  CyclePosition p;
  // The quotient may round across a cycle boundary: the cycle is the one whose start and end
  // bracket t, as on the laid-out plan's knots.
  for (;;) {
    p.cycle = c;
    p.trajectory = &plan.cycle_kinds[cycle_kind(plan, c)];
    p.start = cycle_start(plan, c);
    if (c > 0 && t < p.start) {
      --c;
    } else if (c < last && t >= p.start + p.trajectory->duration()) {
      ++c;
    } else {
      break;
    }
  }
  p.local = std::clamp(t - p.start, 0.0, p.trajectory->duration());
  return p;
}

std::size_t sample_cycles(const Plan& plan, double period, std::size_t first,
                          std::span<double> rows) {
  const int axes = static_cast<int>(plan.via_points.cols());
  const std::size_t stride = sample_stride(axes);
  const double duration = cycles_duration(plan);
  const std::size_t total = sample_count(duration, period);
  std::size_t written = 0;
  int cycle = -1, hint = 0;
  for (std::size_t i = first; i < total && (written + 1) * stride <= rows.size(); ++i, ++written) {
    const double t = sample_time(i, duration, period);
    const CyclePosition at = cycle_at(plan, t);
    if (at.cycle != cycle) hint = 0;
    cycle = at.cycle;
    hint = at.trajectory->segment_at(at.local, hint);
    double* row = rows.data() + written * stride;
    row[0] = t;
    for (int axis = 0; axis < axes; ++axis) {
      const AxisState s = at.trajectory->state_in(hint, axis, at.local);
      row[1 + 4 * axis] = s.p;
      row[2 + 4 * axis] = s.v;
      row[3 + 4 * axis] = s.a;
      row[4 + 4 * axis] = s.j;
    }
  }
  return written;
}

Trajectory lay_out_cycles(const Plan& plan, int first, int last) {
  std::vector<double> durations;
  std::vector<int> degrees;
  for (int c = first; c <= last; ++c) {
    const Trajectory& kind = plan.cycle_kinds[cycle_kind(plan, c)];
    durations.insert(durations.end(), kind.durations().begin(), kind.durations().end());
    for (int k = 0; k < kind.segments(); ++k) degrees.push_back(kind.degree(k));
  }
  Trajectory t;
  const int axes = plan.cycle_kinds.front().axes();
  t.reset(axes, durations, degrees);
  int at = 0;
  for (int c = first; c <= last; ++c) {
    const Trajectory& kind = plan.cycle_kinds[cycle_kind(plan, c)];
    for (int k = 0; k < kind.segments(); ++k, ++at) {
      for (int a = 0; a < axes; ++a) {
        std::copy_n(kind.coefficients(k, a), poly::kCoefficients, t.coefficients(at, a));
      }
    }
  }
  return t;
}

}  // namespace gantry
