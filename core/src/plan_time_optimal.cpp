// Which planner serves a request (planner.hpp): the S-curve construction for rest-to-rest
// moves of 2 or 3 via points, the search for everything else.

#include <sstream>

#include "gantry/planner.hpp"
#include "gantry/point_to_point.hpp"
#include "planning/suppress_modes.hpp"

namespace gantry {

const char* to_string(PlanSource source) {
  switch (source) {
    case PlanSource::kSearch:
      return "search";
    case PlanSource::kPointToPoint:
      return "point_to_point";
    case PlanSource::kStopAndGo:
      return "stop_and_go";
  }
  return "?";
}

Result<Plan> plan_time_optimal(const PlanRequest& request) {
  const double ramp = request.options.jerk_ramp;
  if (!(ramp > 0.0 && ramp <= 0.25)) {
    std::ostringstream os;
    os << "jerk_ramp must be within (0, 0.25], got " << ramp;
    return Error{ErrorCode::kBadInput, os.str()};
  }
  if (!request.options.suppress_modes.empty()) {
    if (Status s = planning::check_suppression_request(request); !s) return s;
    // The retiming works on the search's timing problems (the point-to-point construction has
    // none): a windowed plan is retimed in its last windows, a global one as a whole. Where the
    // windows cannot be brought within the tolerance (and windowing is not forced), the global
    // plan is retimed instead.
    PlanRequest search = request;
    search.options.point_to_point = false;
    Result<Plan> base = plan_by_search(search);
    if (!base) return base;
    if (base.value().windows == 1) return planning::suppress_modes(search, std::move(base).value());
    Result<Plan> windowed = planning::suppress_modes(search, std::move(base).value());
    // The global retiming differentiates the residual through every segment: on long jobs it
    // takes minutes (55 s for a 120-point spiral), so only short jobs fall back to it.
    const auto segments = static_cast<int>(request.via_points.rows()) - 1;
    if (windowed || windowed.error().code != ErrorCode::kInfeasible ||
        request.options.windowing == PlanOptions::Windowing::kOn ||
        segments > request.options.max_refined_segments) {
      return windowed;
    }
    search.options.windowing = PlanOptions::Windowing::kOff;
    Result<Plan> global = plan_by_search(search);
    if (!global) return global;
    return planning::suppress_modes(search, std::move(global).value());
  }
  if (request.options.point_to_point && is_point_to_point(request)) {
    return plan_point_to_point(request);
  }
  return plan_by_search(request);
}

}  // namespace gantry
