// Time-optimal timing of the 434 / 445 / 545 / 5455 interpolations (docs/planning.md): the
// search's entry point, plan_by_search (plan_time_optimal, in plan_time_optimal.cpp, gives
// rest-to-rest moves of 2 and 3 via points to the S-curve construction instead). The request is
// checked once (planning/request.cpp), short jobs get their virtual via points
// (planning/virtual_points.cpp), and the job is planned as one interpolation
// (planning/plan_job.cpp, with the search phases of planning/optimiser.hpp) or cut into windows
// (planning/windowed.cpp), whichever planning/one_cycle.cpp chooses, or cycle by cycle
// (planning/cyclic.cpp).

#include "gantry/planner.hpp"

#include <algorithm>

#include "planning/cyclic.hpp"
#include "planning/one_cycle.hpp"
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

  if (request.options.windowing == PlanOptions::Windowing::kOn) {
    const int segments = static_cast<int>(via.rows()) - 1;
    if (Status s = planning::check_windowing(request, segments, virtual_rows.size()); !s) {
      return s.error();
    }
  }
  if (request.repetitions == 1) {
    if (Status s = planning::plan_one_cycle(request, via, virtual_rows, plan); !s) {
      return s.error();
    }
  } else if (Status s = planning::plan_cyclic(request, via, virtual_rows, ends.value(), plan); !s) {
    return s.error();
  }
  // A plan kept as its timing only has its metrics from its windows already.
  if (plan.laid_out()) plan.metrics = compute_metrics(plan.trajectory);
  return plan;
}

Metrics merge_metrics(const Metrics& first, const Metrics& then) {
  if (first.peak_velocity.empty()) return then;
  Metrics m = first;
  m.duration += then.duration;
  m.jerk_integral_total += then.jerk_integral_total;
  for (std::size_t a = 0; a < m.peak_velocity.size() && a < then.peak_velocity.size(); ++a) {
    m.peak_velocity[a] = std::max(m.peak_velocity[a], then.peak_velocity[a]);
    m.peak_acceleration[a] = std::max(m.peak_acceleration[a], then.peak_acceleration[a]);
    m.peak_jerk[a] = std::max(m.peak_jerk[a], then.peak_jerk[a]);
    m.jerk_integral[a] += then.jerk_integral[a];
  }
  return m;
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
