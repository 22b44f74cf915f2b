#pragma once
// Cyclic jobs (repetitions > 1): the first, middle and last cycle planned once each and laid
// out one after another (internal to core/src/planning).

#include <Eigen/Core>
#include <vector>

#include "gantry/planner.hpp"
#include "request.hpp"

namespace gantry::planning {

// Fills plan.trajectory, via_points, durations, virtual_rows, evaluations, budget_exhausted and
// cycle_first_segment for `request.repetitions` cycles through `via` (virtual rows included).
Status plan_cyclic(const PlanRequest& request, const Eigen::MatrixXd& via,
                   const std::vector<int>& virtual_rows, const JobEnds& ends, Plan& plan);

}  // namespace gantry::planning
