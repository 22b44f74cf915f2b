#pragma once
// A job of one cycle: one global interpolation, windowed, or both with the faster kept, as
// PlanOptions::windowing says (internal to core/src/planning; docs/planning.md).

#include <Eigen/Core>
#include <vector>

#include "gantry/planner.hpp"

namespace gantry::planning {

// Fills plan.trajectory, via_points, durations, virtual_rows, evaluations, budget_exhausted,
// cycle_first_segment and the window fields for a job of one cycle through `via` (virtual rows
// included). Windowing forced on a job it cannot window is refused before (check_windowing).
Status plan_one_cycle(const PlanRequest& request, const Eigen::MatrixXd& via,
                      const std::vector<int>& virtual_rows, Plan& plan);

}  // namespace gantry::planning
