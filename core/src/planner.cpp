// Time-optimal timing of the 434 / 445 / 545 / 5455 interpolations (docs/planning.md): the
// entry point. The request is checked once (planning/request.cpp), short jobs get their
// virtual via points (planning/virtual_points.cpp), and the job is planned as one interpolation
// (planning/plan_job.cpp, with the search phases of planning/optimiser.hpp) or cycle by cycle
// (planning/cyclic.cpp).

#include "gantry/planner.hpp"

#include <algorithm>

#include "planning/cyclic.hpp"
#include "planning/plan_job.hpp"
#include "planning/request.hpp"

namespace gantry {

Result<Plan> plan_time_optimal(const PlanRequest& request) {
  const int axes = static_cast<int>(request.via_points.cols());
  if (Status s = planning::validate_request(request, axes); !s) return s;
  const Method m = request.method;

  // Virtual via points: as many as the method needs, plus those asked for.
  const int points = static_cast<int>(request.via_points.rows());
  const int needed = std::max(0, min_via_points(m) - points);
  const int added = needed + request.options.extra_virtual_points;
  std::vector<int> virtual_rows;
  const Eigen::MatrixXd via =
      planning::insert_virtual_points(request.via_points, added, virtual_rows);

  auto ends = planning::check_job(request, via);
  if (!ends) return ends.error();

  Plan plan;
  plan.method = m;
  plan.virtual_points = added;
  plan.cycles = request.repetitions;

  if (request.repetitions == 1) {
    auto r = planning::plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
                                request.options, request.options.max_evaluations);
    if (!r) return r.error();
    planning::JobPlan& j = r.value();
    plan.trajectory = std::move(j.trajectory);
    plan.via_points = std::move(j.via_points);
    plan.durations = std::move(j.durations);
    plan.virtual_rows = virtual_rows;
    plan.evaluations = j.evaluations;
    plan.budget_exhausted = j.exhausted;
    plan.cycle_first_segment = {0};
  } else if (Status s = planning::plan_cyclic(request, via, virtual_rows, ends.value(), plan); !s) {
    return s.error();
  }
  plan.metrics = compute_metrics(plan.trajectory);
  return plan;
}

}  // namespace gantry
