// A job of one cycle: the choice between the global interpolation and the windowed mode.

#include "one_cycle.hpp"

#include "plan_job.hpp"
#include "windowed.hpp"

namespace gantry::planning {

namespace {

void take(JobPlan& j, const std::vector<int>& virtual_rows, Plan& plan) {
  plan.trajectory = std::move(j.trajectory);
  plan.via_points = std::move(j.via_points);
  plan.durations = std::move(j.durations);
  plan.virtual_rows = virtual_rows;
  plan.evaluations = j.evaluations;
  plan.budget_exhausted = j.exhausted;
  plan.cycle_first_segment = {0};
}

}  // namespace

Status plan_one_cycle(const PlanRequest& request, const Eigen::MatrixXd& via,
                      const std::vector<int>& virtual_rows, Plan& plan) {
  const Method m = request.method;
  const int segments = static_cast<int>(via.rows()) - 1;
  using Windowing = PlanOptions::Windowing;
  const Windowing windowing = request.options.windowing;
  const bool windowed =
      virtual_rows.empty() &&
      (windowing == Windowing::kOn ||
       (windowing == Windowing::kAuto &&
        windowing_pays(m, segments, request.start, request.end, request.options)));
  // kAuto on a short job plans it both ways and keeps the faster plan (each costs milliseconds,
  // and neither wins everywhere: docs/planning.md); long jobs are windowed.
  const bool both =
      windowed && windowing == Windowing::kAuto && segments <= request.options.max_refined_segments;
  int budget = request.options.max_evaluations;
  Result<JobPlan> global = Error{ErrorCode::kBadInput, "not planned"};
  if (!windowed || both) {
    global = plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
                      request.options, budget);
    if (!global) return global.status();
    budget -= global.value().evaluations;
    if (!windowed) {
      take(global.value(), virtual_rows, plan);
      return {};
    }
  }
  Result<WindowedJob> w = Error{ErrorCode::kBudgetExhausted, "no budget left"};
  if (budget > 0) {
    w = plan_windowed(m, via, request.start, request.end, request.limits, request.options, budget);
  }
  if (!w) {
    // Forced, its refusal is the answer; chosen by kAuto, the global plan stands in.
    if (windowing == Windowing::kOn) return w.status();
    if (!both) {
      global = plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
                        request.options, request.options.max_evaluations);
      if (!global) return global.status();
    }
    take(global.value(), virtual_rows, plan);
    return {};
  }
  const int spent = both ? global.value().evaluations : 0;
  if (both && !(w.value().duration < global.value().trajectory.duration())) {
    take(global.value(), virtual_rows, plan);
    plan.evaluations += w.value().job.evaluations;
    return {};
  }
  WindowedJob& j = w.value();
  take(j.job, virtual_rows, plan);
  plan.evaluations += spent;
  plan.windows = static_cast<int>(j.bounds.size()) - 1;
  plan.window_first_segment = std::move(j.bounds);
  plan.window_states = std::move(j.states);
  if (!request.options.lay_out) plan.metrics = j.metrics;
  return {};
}

}  // namespace gantry::planning
