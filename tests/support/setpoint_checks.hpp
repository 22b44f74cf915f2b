#pragma once
// Checks on every setpoint the RT loop commanded (its SetpointTrace): position, velocity,
// acceleration and jerk within the machine limits, each on its own (the setpoint's fields) and as
// the drive sees them (finite differences of the positions, one cycle apart). A k-th difference
// of a trajectory whose k-th derivative stays within a limit stays within limit x cycle^k, so
// the bounds are tight. Differences are taken per axis over cycles whose drive followed the
// stream; a drive that did not (not enabled, quick-stopping, lost) is sent its own position, and
// where it follows again the stream commands where it stands.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/runtime/cycle_loop.hpp"

namespace gantry::test {

// Empty if every setpoint keeps the limits, else the first violation.
inline std::string check_setpoints(const std::vector<runtime::SentSetpoint>& trace, double dt,
                                   const Limits& limits, int axes = 3) {
  constexpr double kRel = 1e-6, kAbs = 1e-9;  // [mm]: far below one drive count
  char buf[320];
  auto within = [](double x, double lo, double hi) {
    return x >= lo * (1 + kRel) - kAbs && x <= hi * (1 + kRel) + kAbs;
  };
  std::vector<std::size_t> run(axes, 0);  // entries the axis has followed in a row, up to this
  for (std::size_t i = 0; i < trace.size(); ++i) {
    const runtime::Setpoint& s = trace[i].setpoint;
    for (int a = 0; a < axes; ++a) {
      run[a] = trace[i].followed[a] ? run[a] + 1 : 0;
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
        if (run[a] < static_cast<std::size_t>(k) + 2) continue;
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

// One drive as the trace shows it: its index in the record, its axis and its scale (a
// dual-drive axis has two, each with its own sign, offset and counts per mm).
struct TracedDrive {
  int drive = 0;
  int axis = 0;
  canopen::AxisScale scale;
};

// Empty if, in every entry in which the drive followed the stream, its target is exactly the
// axis's setpoint in its own counts (so what check_setpoints proves of the setpoint's p, v, a, j
// holds for this drive), and between two followed entries the target never steps by more than
// the axis's velocity limit x dt in its counts plus one count of rounding; else the first
// violation.
inline std::string check_drive_targets(const std::vector<runtime::SentSetpoint>& trace, double dt,
                                       const Limits& limits, const TracedDrive& d) {
  char buf[320];
  const AxisLimits& l = limits.axes[d.axis];
  const double max_step = std::max(-l.v_min, l.v_max) * dt * d.scale.counts_per_mm + 1.0;
  for (std::size_t i = 0; i < trace.size(); ++i) {
    if (!trace[i].followed[d.drive]) continue;
    const auto want = d.scale.to_counts(trace[i].setpoint.position[d.axis]);
    if (!want || *want != trace[i].targets[d.drive]) {
      std::snprintf(buf, sizeof buf,
                    "entry %zu drive %d: target %d counts, the axis's setpoint %.9f mm is %d", i,
                    d.drive, trace[i].targets[d.drive], trace[i].setpoint.position[d.axis],
                    want.value_or(0));
      return buf;
    }
    if (i > 0 && trace[i - 1].followed[d.drive]) {
      const double step =
          std::fabs(static_cast<double>(trace[i].targets[d.drive]) - trace[i - 1].targets[d.drive]);
      if (step > max_step) {
        std::snprintf(buf, sizeof buf,
                      "entry %zu drive %d: the target steps %.0f counts (max %.1f)", i, d.drive,
                      step, max_step);
        return buf;
      }
    }
  }
  return {};
}

}  // namespace gantry::test
