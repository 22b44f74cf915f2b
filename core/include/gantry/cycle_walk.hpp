#pragma once
// Walking a cyclic plan kept as its kinds of cycle (Plan::cycle_kinds, PlanOptions::lay_out =
// false): which cycle holds a job time, and the setpoints sampled from it, with no cycle ever
// copied. Cycle c starts at first + (c - 1) x middle: one product, not a running sum, so the
// start of cycle 10^4 carries no more rounding than that of cycle 2.

#include <cstddef>
#include <span>

#include "gantry/planner.hpp"

namespace gantry {

// Which kind of cycle cycle c (0 .. cycles - 1) of a compact cyclic plan is: an index into
// plan.cycle_kinds.
int cycle_kind(const Plan& plan, int c);
// The job time at which cycle c begins.
double cycle_start(const Plan& plan, int c);
// The whole planned time of a compact cyclic plan (all cycles).
double cycles_duration(const Plan& plan);

struct CyclePosition {
  int cycle = 0;                           // 0 .. cycles - 1
  const Trajectory* trajectory = nullptr;  // the kind that cycle runs
  double start = 0.0;                      // job time at which that cycle begins
  double local = 0.0;                      // t - start, within [0, trajectory->duration()]
};
// The cycle that holds job time t (clamped to the plan), and the time within it.
CyclePosition cycle_at(const Plan& plan, double t);

// As sample() for a trajectory: samples first, first+1, ... of the whole compact cyclic plan at
// `period` into `rows` (t, then p, v, a, j per axis) until the buffer or the plan ends; returns
// the rows written. Never allocates.
std::size_t sample_cycles(const Plan& plan, double period, std::size_t first,
                          std::span<double> rows);

// Cycles [first, last] laid out as one trajectory, time 0 at the start of cycle `first` (for a
// consumer that needs a stretch of the path as one piece: a record, a search for headroom).
Trajectory lay_out_cycles(const Plan& plan, int first, int last);

}  // namespace gantry
