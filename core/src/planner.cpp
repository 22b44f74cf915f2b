// Time-optimal timing of the 434 / 445 / 545 / 5455 interpolations (docs/planning.md): the
// search's entry point, plan_by_search (plan_time_optimal, in plan_time_optimal.cpp, gives
// rest-to-rest moves of 2 and 3 via points to the S-curve construction instead). The request is
// checked once (planning/request.cpp), short jobs get their virtual via points
// (planning/virtual_points.cpp), and the job is planned as one interpolation
// (planning/plan_job.cpp, with the search phases of planning/optimiser.hpp), cut into windows
// (planning/windowed.cpp), or cycle by cycle (planning/cyclic.cpp).

#include "gantry/planner.hpp"

#include <algorithm>

#include "planning/cyclic.hpp"
#include "planning/plan_job.hpp"
#include "planning/request.hpp"
#include "planning/windowed.hpp"

namespace gantry {

Result<Plan> plan_by_search(const PlanRequest& request) {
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

  const int segments = static_cast<int>(via.rows()) - 1;
  using Windowing = PlanOptions::Windowing;
  const Windowing windowing = request.options.windowing;
  if (windowing == Windowing::kOn) {
    if (Status s = planning::check_windowing(request, segments, virtual_rows.size()); !s) {
      return s.error();
    }
  }
  const bool windowed =
      request.repetitions == 1 && virtual_rows.empty() &&
      (windowing == Windowing::kOn ||
       (windowing == Windowing::kAuto &&
        planning::windowing_pays(m, segments, request.start, request.end, request.options)));
  // kAuto on a short job plans it both ways and keeps the faster plan (each costs milliseconds,
  // and neither wins everywhere: docs/planning.md); long jobs are windowed.
  const bool both =
      windowed && windowing == Windowing::kAuto && segments <= request.options.max_refined_segments;
  Result<planning::JobPlan> global = Error{ErrorCode::kOk, ""};
  int budget = request.options.max_evaluations;
  if (both) {
    global = planning::plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
                                request.options, budget);
    if (!global) return global.error();
    budget -= global.value().evaluations;
  }
  if (windowed && budget > 0) {
    auto r = planning::plan_windowed(m, via, request.start, request.end, request.limits,
                                     request.options, budget);
    // Forced, its refusal is the answer; chosen by kAuto, the global plan stands in.
    if (!r && windowing == Windowing::kOn) return r.error();
    if (r && both &&
        !(r.value().job.trajectory.duration() < global.value().trajectory.duration())) {
      global.value().evaluations += r.value().job.evaluations;
    } else if (r) {
      if (both) r.value().job.evaluations += global.value().evaluations;
      planning::WindowedJob& j = r.value();
      plan.trajectory = std::move(j.job.trajectory);
      plan.via_points = std::move(j.job.via_points);
      plan.durations = std::move(j.job.durations);
      plan.evaluations = j.job.evaluations;
      plan.budget_exhausted = j.job.exhausted;
      plan.cycle_first_segment = {0};
      plan.windows = static_cast<int>(j.bounds.size()) - 1;
      plan.window_first_segment = std::move(j.bounds);
      plan.window_states = std::move(j.states);
      plan.metrics = compute_metrics(plan.trajectory);
      return plan;
    }
  }
  if (request.repetitions == 1) {
    auto r =
        both ? std::move(global)
             : planning::plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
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

std::optional<PlanOptions::Windowing> parse_windowing(std::string_view text) {
  if (text == "on") return PlanOptions::Windowing::kOn;
  if (text == "off") return PlanOptions::Windowing::kOff;
  if (text == "auto") return PlanOptions::Windowing::kAuto;
  return std::nullopt;
}

const char* planning_mode(const Plan& plan) {
  return plan.window_first_segment.empty() ? "global" : "windowed";
}

Status build_window(const Plan& plan, int w, Interpolator& solver, Trajectory& out) {
  if (plan.window_first_segment.empty() || w < 0 || w >= plan.windows) {
    return {ErrorCode::kBadInput, "window " + std::to_string(w) + " of a plan with " +
                                      std::to_string(plan.windows) + " windows"};
  }
  return planning::build_window(plan.method, plan.via_points, plan.durations,
                                plan.window_first_segment, plan.window_states, w, solver, out);
}

}  // namespace gantry
