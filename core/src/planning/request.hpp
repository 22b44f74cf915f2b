#pragma once
// Everything the planner refuses before it searches (internal to core/src/planning): malformed
// options, limits and cycle settings, boundary states the method cannot impose or the limits
// exclude, a job with no motion. Each refusal is a value with a precise message.

#include <Eigen/Core>

#include "gantry/planner.hpp"

namespace gantry::planning {

// The boundary states of every kind of cycle.
struct JobEnds {
  BoundaryState first_start;  // start of the first (or only) cycle
  BoundaryState last_end;     // end of the last (or only) cycle
  BoundaryState boundary;     // every cycle boundary of a cyclic job (empty otherwise)
};

// Sizes, options, limits and cycle settings of the request, before anything is built.
Status validate_request(const PlanRequest& r, int axes);

// With the virtual via points inserted (`via`): the refusals of cyclic jobs, the shapes of the
// boundary states and whether the method can impose them, values the limits exclude, and a
// job with no motion at all. On success, the boundary states of every cycle kind.
Result<JobEnds> check_job(const PlanRequest& r, const Eigen::MatrixXd& via);

}  // namespace gantry::planning
