#pragma once
// Local headroom: a feed ramp (a hold, or the climb back to 100 %) bounded with the plan's peaks
// over the stretch of path the ramp covers instead of over the whole plan. A time-optimal plan
// reaches a machine limit only on parts of its path (its accelerations are at the limit while it
// accelerates, not while it cruises), so a ramp that starts where the stretch ahead leaves
// headroom keeps every setpoint within the limits even on a plan that uses them to the full at
// 100 %. The bound is (1)-(3) of docs/math.md ("Feed override and hold") applied to the window
// [tau0, tau0 + L] of job time the ramp sweeps; the search finds the first tau0 at or after now
// where the ramp, bounded with that window's exact peaks, ends inside the window.
// Pure, fixed-size, allocation-free: the planner thread runs it when a hold or resume comes and
// while it samples.

#include <array>

#include "gantry/planner.hpp"
#include "gantry/trajectory.hpp"
#include "motion/feed_rate.hpp"

namespace gantry::daemon::motion {

// The exact peaks |p'|, |p''|, |p'''| per axis of `traj` over [t0, t1] (its own time), from the
// roots of the next derivative on every piece of segment the interval covers.
struct WindowPeaks {
  int axes = 0;
  std::array<double, kMaxFeedAxes> v{}, a{}, j{};
};
WindowPeaks window_peaks(const Trajectory& traj, double t0, double t1);

struct LocalRamp {
  bool found = false;
  double wait_s = 0.0;    // at the current rate before the ramp starts [s of real time]
  double ramp_s = 0.0;    // the ramp itself [s]
  double tau0 = 0.0;      // job time where the ramp starts
  double tau1 = 0.0;      // job time where it ends (at rest for a hold)
  int evaluations = 0;    // windows bounded (the cost of the search)
  FeedBound bound = FeedBound::kNone;  // hold not found: what stood in the way last
  int axis = 0;
};

// The first ramp from `from` (its r' must be 0) to `target` that starts at a job time
// tau0 >= from.tau (tau0 = from.tau when from.r = 0: a rate of 0 never gets anywhere) and ends
// by `tau_end`, bounded with the peaks of [tau0, tau1]. `traj` covers job time
// [offset, offset + traj.duration()] (a window of a timing-only plan, or the whole plan with
// offset 0); tau_end <= offset + traj.duration(). `machine` is the configuration's limits.
// `step` is the coarsest spacing of the candidates tau0 in job time (the search refines it near
// the ramp's own length). At most `max_evaluations` windows are bounded. On success `out` is the
// profile (constant rate for wait_s, then the S-ramp, then the target), from real time 0.
LocalRamp find_local_ramp(const Trajectory& traj, double offset, double tau_end,
                          const FeedState& from, double target, const Limits& machine, double step,
                          FeedProfile& out, int max_evaluations = 4000);

}  // namespace gantry::daemon::motion
