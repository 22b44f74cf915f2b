#pragma once
// Local headroom: a feed ramp (a hold, or the climb back to 100 %) bounded with the plan's peaks
// over the stretch of path the ramp covers instead of over the whole plan. A time-optimal plan
// reaches a machine limit only on parts of its path (its accelerations are at the limit while it
// accelerates, not while it cruises), so a ramp that starts where the path ahead leaves headroom
// keeps every setpoint within the limits even on a plan that uses them to the full at 100 %.
// The bound is (1)-(3) of docs/math.md ("Feed override and hold") applied piece by piece: the ramp
// is cut into pieces of equal time, and on each the rate's own range and the exact peaks of the
// job times it sweeps must leave the machine limits. The search finds the first start at or
// after now where some ramp passes.
// Pure and allocation-free once made (its bins are fixed-size): the planner thread runs it when a
// hold, resume or climb comes.

#include <array>
#include <memory>

#include "gantry/motion/feed_rate.hpp"
#include "gantry/planner.hpp"
#include "gantry/trajectory.hpp"

namespace gantry::daemon::motion {

// The exact ranges of p', p'', p''' per axis of `traj` over [t0, t1] (its own time), from the
// roots of the next derivative on every piece of segment the interval covers.
struct WindowRanges {
  int axes = 0;
  std::array<std::array<Interval, protocol::kMaxAxes>, 3>
      d{};                                 // d[0] = p', d[1] = p'', d[2] = p'''
  double peak(int order, int axis) const;  // max |.| of d[order - 1]
};
WindowRanges window_ranges(const Trajectory& traj, double t0, double t1);

struct LocalRamp {
  bool found = false;
  double wait_s = 0.0;  // at the current rate before the ramp starts [s of real time]
  double ramp_s = 0.0;  // the ramp itself [s]
  double tau0 = 0.0;    // job time where the ramp starts
  double tau1 = 0.0;    // job time where it ends (at rest for a hold)
  int candidates = 0;   // starts tried
  int bins = 0;         // bins of path bounded (the search's main cost)
  // The search stopped at its budget of starts: none passed before job time next_start; go on
  // from there (the caller, between setpoints: the search never holds up the ring for long).
  bool unfinished = false;
  double next_start = 0.0;
};

// The search, with its bins: the path ahead cut into bins of job time whose exact ranges are
// computed once per search, as far as the search reaches. A stretch's range is the hull of its
// bins' (never narrower than the exact one: the bins cover the stretch).
class HeadroomSearch {
 public:
  static constexpr int kBins = 2048;
  static constexpr double kBinS = 0.002;  // the finest bin [s of job time]
  static constexpr int kPieces = 16;      // pieces of a ramp checked one by one
  // The r' and r'' bounds tried per start: each of the two ladders has this many rungs.
  static constexpr int kScales = 6;

  HeadroomSearch();

  // The first ramp from `from` (its r' must be 0) to `target` that starts at a job time
  // tau0 >= from.tau (tau0 = from.tau when from.r = 0: a rate of 0 never gets anywhere), ends by
  // `tau_end` and keeps the machine limits on every piece. `traj` covers job time
  // [offset, offset + traj.duration()] (the whole plan with offset 0, or some windows of a
  // timing-only plan). On success `out` is the profile from real time 0: the rate in force for
  // wait_s, then the S-ramp, then the target.
  // The search starts at job time max(from.tau, first_start) and tries at most `max_starts`
  // starts (then unfinished).
  LocalRamp find(const Trajectory& traj, double offset, double tau_end, const FeedState& from,
                 double target, const Limits& machine, FeedProfile& out, double first_start = 0.0,
                 int max_starts = 1 << 30);

 private:
  // The ranges over job times [t0, t1] from the bins (computing those not yet known).
  void ranges(double t0, double t1, WindowRanges& out);
  // Whether the ramp `p` (real time 0 = its start at job time tau0) keeps the limits, piece by
  // piece.
  bool passes(const FeedProfile& p, const Limits& machine);

  std::unique_ptr<WindowRanges[]> bins_;
  const Trajectory* traj_ = nullptr;
  double offset_ = 0.0, start_ = 0.0, width_ = kBinS;
  int known_ = 0, axes_ = 0;
};

}  // namespace gantry::daemon::motion
