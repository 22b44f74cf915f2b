#pragma once
// The searches the planner's own phases replaced, kept for the side-by-side benchmarks and the
// test that the replacements are better (docs/planning.md): forward-difference Jacobians for
// SLSQP, and the coordinate descent that preceded the smoothed search of long jobs. They plug
// into the planner's internal job planning (core/src/planning/plan_job.hpp).

#include "gantry/planner.hpp"
#include "planning/plan_job.hpp"

namespace gantry::bench {

// SLSQP's Jacobian by forward differences: one evaluation, plus one per variable.
const planning::JacobianSource& forward_difference_jacobian();

// Coordinate descent on the scaled total time, one duration at a time, tightest segments first
// and lengthened first (they hold the common scale up), slack ones shortened first; a step
// grows on success and halves on failure. One evaluation per trial.
std::vector<double> coordinate_descent(planning::Optimiser& opt, std::vector<double> x,
                                       int max_evaluations);

// plan_time_optimal for a rest-to-rest job without virtual via points or cycles, with the
// given variants of the search (the planner's own where null).
Result<Plan> plan_with(const PlanRequest& request, const planning::SearchVariants& variants);

}  // namespace gantry::bench
