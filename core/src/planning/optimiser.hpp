#pragma once
// The planner's search over one timing problem (TimingModel: one interpolation, or a job cut into
// windows), internal to core/src/planning. One object holds
// the bookkeeping every phase shares (the budget, the best feasible point so far, what SLSQP's
// iterates have seen); each phase is a member defined in a file of its own:
//   equalise.cpp          phase 1, segment equalisation (rest to rest)
//   smoothed_search.cpp   phase 2 for long rest-to-rest jobs, L-BFGS on a smoothed scaled time
//   slsqp.cpp             phase 2, SLSQP refinement, and the min-max feasibility phase
//   feasible_shift.cpp    the common-scale search that makes a point feasible
// For rest-to-rest jobs every evaluated point is made feasible by the exact time scaling, so
// the best plan so far is always feasible; otherwise only feasible points are recorded.

#include <limits>
#include <nlopt.hpp>
#include <span>
#include <vector>

#include "gantry/result.hpp"
#include "gantry/timing.hpp"

namespace gantry::planning {

// Best plan found so far, as optimisation variables.
struct Best {
  std::vector<double> x;
  double time = std::numeric_limits<double>::infinity();
  bool found() const { return !x.empty(); }
};

// Below this largest constraint value a point counts as feasible for the optimiser: the
// constraints are r-th roots of peak / limit, so it keeps every peak below limit * (1 + 3e-10),
// inside the 1e-9 that check_limits allows.
inline constexpr double kFeasibleMargin = 1e-10;
// Within this largest constraint value a point is close enough to feasible for the common
// scale to pull it in at a negligible cost in time.
inline constexpr double kNearFeasible = 1e-6;

// Where SLSQP follows the equalisation of a 445 / 545 / 5455 job, equalisation stops at its
// first accepted step that gains less than this fraction of the scaled time: on the quartic
// chain its steps shrink geometrically (pick-and-place 5455: 60 steps from 7.06 s to 6.73 s)
// while SLSQP takes the same ground in a few iterates. Measured on the paper's tasks (all 20
// totals of paper_comparison equal or shorter, pick-and-place 5455 79 -> 17 evaluations) and 40
// random jobs of 5-24 via points (the same plans but a few, within 2e-4 either way);
// docs/planning.md.
inline constexpr double kEqualiseLeastGain = 0.1;

class Optimiser;

// Where SLSQP's constraint Jacobian comes from. The planner's is exact (one evaluation per
// iterate, from the interpolation's sensitivities); the benchmarks plug in forward differences
// for the side-by-side comparison (tests/bench/search_alternatives.cpp).
struct JacobianSource {
  // NLopt's constraint callback; its `data` is the Optimiser.
  nlopt::mfunc constraints;
  // Evaluations one call with a gradient costs, for a problem of this many variables.
  int (*evaluations_per_iterate)(int variables);
};
const JacobianSource& exact_jacobian();

class Optimiser {
 public:
  Optimiser(TimingModel& p, int budget, const JacobianSource& jacobian = exact_jacobian())
      : p_(p), budget_(budget), jacobian_(jacobian) {}

  TimingModel& problem() { return p_; }
  // Evaluations SLSQP spends per iterate.
  int per_iterate() const { return jacobian_.evaluations_per_iterate(p_.variables()); }

  // The whole budget is spent: nothing more can be evaluated.
  bool exhausted() const { return exhausted_; }
  void mark_exhausted() { exhausted_ = true; }
  // Some SLSQP run stopped at its share of the budget before converging.
  bool capped() const { return capped_; }
  const Status& error() const { return error_; }
  Best& best() { return best_; }
  int budget() const { return budget_; }

  bool can_spend(int evals) const { return p_.evaluations() + evals <= budget_; }
  // Asks the NLopt run in progress, if any, to stop.
  void stop_run() {
    if (opt_handle_ != nullptr) opt_handle_->force_stop();
  }

  // Evaluates x and records it as a candidate; false if the budget or the solver refused.
  bool evaluate(const std::vector<double>& x, double* g, double* jacobian = nullptr);
  // The same for the smoothed search's fused evaluation (TimingModel::evaluate_smoothed).
  bool evaluate_smoothed(const std::vector<double>& x, double beta, double& smoothed,
                         std::span<double> gradient);

  // What an SLSQP run has seen, beyond the feasible best: its iterates sit on the boundary of
  // the feasible set, often a rounding error outside it, and then NLopt hands back its
  // starting point. The least violating point (for the min-max phase) and the fastest point
  // within a hair of feasibility (for refinement without a time scaling, pulled inside by
  // feasible_shift afterwards) are kept here instead.
  struct Seen {
    std::vector<double> least_x;
    double least_violation = std::numeric_limits<double>::infinity();
    std::vector<double> near_x;
    double near_time = std::numeric_limits<double>::infinity();
  };
  void forget_seen() { seen_ = Seen{}; }

  // The least violating point of the whole search.
  const std::vector<double>& least_violating() const { return least_x_; }

  // Phase 1 (rest-to-rest jobs only), equalise.cpp; stops early once a step gains less than
  // `least_gain` (relative).
  std::vector<double> equalise(std::vector<double> x, int steps, double least_gain = 0.0);
  // Phase 2 for long rest-to-rest jobs, smoothed_search.cpp.
  std::vector<double> smooth_descent(std::vector<double> x, int max_evaluations);
  // Smallest common shift of the log-durations that makes x feasible, feasible_shift.cpp.
  bool feasible_shift(std::vector<double>& x);
  // Whether refine() leaves constraints far from their limits out of SLSQP's subproblem
  // (slsqp.cpp); off for jobs with virtual via points, whose multi-start search it misleads.
  void prune_inactive_constraints(bool on) { prune_inactive_ = on; }
  // Phase 2: SLSQP from x, slsqp.cpp.
  std::vector<double> refine(std::vector<double> x, int max_evaluations);
  // Phase 0 for jobs with boundary values: min-max SLSQP on the largest constraint, slsqp.cpp.
  std::vector<double> restore_feasibility(std::vector<double> x, int max_evaluations);

  // The exact constraints and Jacobian as an NLopt callback (exact_jacobian()).
  static void exact_constraints_cb(unsigned m, double* result, unsigned n, const double* x,
                                   double* grad, void* data);

 private:
  void track(const std::vector<double>& x);
  void record(const std::vector<double>& x);

  std::vector<double> refine_subset(std::vector<double> x, int max_evaluations);
  static void subset_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                        void* data);
  static double last_variable_cb(unsigned n, const double* x, double* grad, void* data);
  static void minmax_cb(unsigned m, double* result, unsigned n, const double* z, double* grad,
                        void* data);
  static double smooth_cb(unsigned n, const double* x, double* grad, void* data);
  static double objective_cb(unsigned n, const double* x, double* grad, void* data);

  TimingModel& p_;
  int budget_;
  JacobianSource jacobian_;
  bool minmax_stop_ = false;
  double beta_ = 1.0;
  std::vector<double> smooth_g_, smooth_grad_;  // constraints, then their weights; gradient
  bool prune_inactive_ = true;
  std::vector<int> subset_;  // the constraints SLSQP's refinement sees
  std::vector<double> subset_g_, subset_jacobian_;
  Seen seen_;
  std::vector<double> least_x_;
  double least_violation_ = std::numeric_limits<double>::infinity();
  Best best_;
  bool exhausted_ = false;
  bool capped_ = false;
  Status error_;
  double time_scale_ = 1.0;
  nlopt::opt* opt_handle_ = nullptr;
};

}  // namespace gantry::planning
