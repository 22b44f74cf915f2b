#pragma once
// Checks on every setpoint the RT loop commanded (its SetpointTrace): position, velocity,
// acceleration and jerk within the machine limits, each on its own (the setpoint's fields) and as
// the drive sees them (finite differences of the positions, one cycle apart). A k-th difference
// of a trajectory whose k-th derivative stays within a limit stays within limit x cycle^k, so
// the bounds are tight. The stream may jump only where the drives were enabled again (the loop
// then commands where they stand).

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "runtime/cycle_loop.hpp"

namespace gantry::test {

// Empty if every setpoint keeps the limits, else the first violation.
inline std::string check_setpoints(const std::vector<runtime::SentSetpoint>& trace, double dt,
                                   const Limits& limits, int axes = 3) {
  constexpr double kRel = 1e-6, kAbs = 1e-9;  // [mm]: far below one drive count
  char buf[320];
  auto within = [](double x, double lo, double hi) {
    return x >= lo * (1 + kRel) - kAbs && x <= hi * (1 + kRel) + kAbs;
  };
  std::size_t start = 0;  // first entry of the current enabled stretch
  for (std::size_t i = 0; i < trace.size(); ++i) {
    if (i > 0 && trace[i].enabled && !trace[i - 1].enabled) start = i;
    const runtime::Setpoint& s = trace[i].setpoint;
    for (int a = 0; a < axes; ++a) {
      const AxisLimits& l = limits.axes[a];
      const double d[3] = {s.velocity[a], s.acceleration[a], s.jerk[a]};
      const double lo[3] = {l.v_min, l.a_min, l.j_min}, hi[3] = {l.v_max, l.a_max, l.j_max};
      const char* what[3] = {"velocity", "acceleration", "jerk"};
      for (int k = 0; k < 3; ++k) {
        // The setpoint's own fields.
        if (!within(d[k], lo[k] - kAbs, hi[k] + kAbs)) {
          std::snprintf(buf, sizeof buf, "entry %zu axis %d: %s %.9g outside [%g, %g]", i, a,
                        what[k], d[k], lo[k], hi[k]);
          return buf;
        }
        // The positions the drive sees: k+1-th difference over the last k+2 entries.
        if (i < start + k + 1) continue;
        const std::vector<runtime::SentSetpoint>& t = trace;
        double diff = 0.0;
        if (k == 0) diff = t[i].setpoint.position[a] - t[i - 1].setpoint.position[a];
        if (k == 1) {
          diff = t[i].setpoint.position[a] - 2 * t[i - 1].setpoint.position[a] +
                 t[i - 2].setpoint.position[a];
        }
        if (k == 2) {
          diff = t[i].setpoint.position[a] - 3 * t[i - 1].setpoint.position[a] +
                 3 * t[i - 2].setpoint.position[a] - t[i - 3].setpoint.position[a];
        }
        const double scale = std::pow(dt, k + 1);
        if (!within(diff, lo[k] * scale, hi[k] * scale)) {
          std::snprintf(buf, sizeof buf,
                        "entry %zu axis %d: the positions' %s is %.6g (limit [%g, %g]): p = %.9f "
                        "after %.9f",
                        i, a, what[k], diff / scale, lo[k], hi[k], t[i].setpoint.position[a],
                        t[i - 1].setpoint.position[a]);
          return buf;
        }
      }
    }
  }
  return {};
}

}  // namespace gantry::test
