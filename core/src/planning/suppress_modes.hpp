#pragma once
// Vibration-aware timing (docs/vibration.md): the time-optimal timing of a one-cycle job with
// the residual of given structural modes as a constraint. Internal to core/src/planning.

#include "gantry/planner.hpp"

namespace gantry::planning {

// Takes `base`, the time-optimal plan of `request` as one global interpolation, and retimes it
// (durations and virtual via points; the via points stay exact) for the least total time whose
// residual of every mode of request.options.suppress_modes is at most
// request.options.residual_tolerance, within the same limits. Refuses with the best residual it
// reached when no timing within the budget meets the tolerance.
Result<Plan> suppress_modes(const PlanRequest& request, Plan base);

// The refusals before any planning: modes given for a cyclic job, for a job that does not end at
// rest, or with a bad mode or tolerance.
Status check_suppression_request(const PlanRequest& request);

}  // namespace gantry::planning
