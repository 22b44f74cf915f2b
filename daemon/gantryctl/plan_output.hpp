#pragma once
// What `gantryctl plan` writes: the sampled trajectory CSV, the summary JSON, and the human
// summary or method comparison on standard output.

#include <ostream>
#include <string>
#include <vector>

#include "gantry/method.hpp"
#include "gantry/metrics.hpp"
#include "gantry/planner.hpp"
#include "gantry/result.hpp"
#include "gantry/trajectory.hpp"

namespace gantry::cli {

struct PlanReport {
  Method method = Method::k5455;
  Trajectory trajectory;
  std::vector<double> durations;
  Metrics metrics;
  double planning_ms = 0.0;       // wall time of the interpolation or optimisation alone
  long planning_page_faults = 0;  // the process's page faults in that time (getrusage)
  bool optimised = false;         // durations chosen by the optimiser (else given by the user)
  int virtual_points = 0;
  int evaluations = 0;
  bool budget_exhausted = false;
  int via_points = 0;                       // as given by the job (virtual ones not counted)
  std::string mode = "global";              // "windowed" or "global" (planning_mode)
  int windows = 1;                          // interpolations the trajectory is made of
  PlanSource source = PlanSource::kSearch;  // which planner (when optimised)
  // The jerk-limited optimum of a 2-point rest-to-rest move (Plan::jerk_limited_optimum), 0 if
  // the planner did not give one.
  double jerk_limited_optimum = 0.0;
  // With --suppress-mode / [[modes]]: the predicted residual of every mode and axis, and the
  // time-optimal plan's total time before the retiming (0: it needed none).
  std::vector<ModeResidual> residuals;
  double time_optimal_duration = 0.0;
};

// Rows t, x_p, x_v, x_a, x_j, y_p, ... at t = 0, S, 2S, ... and exactly at the end.
Status write_trajectory_csv(const Trajectory& traj, double period, const std::string& path);
Status write_summary_json(const std::vector<PlanReport>& reports, const std::string& path);
void print_summary(const PlanReport& report, std::ostream& out);
void print_comparison(const std::vector<PlanReport>& reports, std::ostream& out);

}  // namespace gantry::cli
