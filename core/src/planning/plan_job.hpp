#pragma once
// The job-level orchestration of one interpolation job (one cycle), internal to
// core/src/planning: a feasible start, the search phases of optimiser.hpp, and the rebuild and
// exact verification of the best plan.

#include <Eigen/Core>
#include <vector>

#include "gantry/planner.hpp"
#include "optimiser.hpp"

namespace gantry::planning {

// One interpolation job planned to optimality within its budget.
struct JobPlan {
  Trajectory trajectory;
  Eigen::MatrixXd via_points;
  std::vector<double> durations;
  int evaluations = 0;
  bool exhausted = false;
};

// A search of long rest-to-rest jobs, run after equalisation with at most `max_evaluations`.
using LongJobSearch = std::vector<double> (*)(Optimiser& opt, std::vector<double> x,
                                              int max_evaluations);

// The planner's own phases are the defaults; the benchmarks plug in the alternatives they
// compare them with (tests/bench/search_alternatives.hpp).
struct SearchVariants {
  LongJobSearch long_job_search = nullptr;   // null: the smoothed L-BFGS search
  const JacobianSource* jacobian = nullptr;  // null: the exact Jacobian
};

// Per segment, the slowest axis's time for its distance alone under each limit taken by
// itself: the initial shape (only the shape matters much; the scale is fixed afterwards).
std::vector<double> initial_durations(const Eigen::MatrixXd& via, const Limits& limits);
// Gives every segment of zero duration (a via point repeated) a quarter of the mean duration
// of the others: time to turn around in.
void fill_resting_segments(std::vector<double>& T);

// Splits the longest segments of `via` by `count` virtual via points, evenly placed on the
// chord; `virtual_rows` receives the rows that are virtual.
Eigen::MatrixXd insert_virtual_points(const Eigen::MatrixXd& via, int count,
                                      std::vector<int>& virtual_rows);

bool is_rest(const BoundaryState& s);

// Plans one job from `start` to `end` through `via` (virtual rows included) in `budget`
// evaluations, or says why not.
Result<JobPlan> plan_job(Method method, const Eigen::MatrixXd& via,
                         const std::vector<int>& virtual_rows, const BoundaryState& start,
                         const BoundaryState& end, const Limits& limits, const PlanOptions& options,
                         int budget, const SearchVariants& variants = {});

}  // namespace gantry::planning
