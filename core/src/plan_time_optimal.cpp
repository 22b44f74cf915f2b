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
    // The retiming works on one global interpolation (timing.hpp's problem): the time-optimal
    // plan of that kind is its start.
    PlanRequest global = request;
    global.options.windowing = PlanOptions::Windowing::kOff;
    global.options.point_to_point = false;
    Result<Plan> base = plan_by_search(global);
    if (!base) return base;
    return planning::suppress_modes(global, std::move(base).value());
  }
  if (request.options.point_to_point && is_point_to_point(request)) {
    return plan_point_to_point(request);
  }
  return plan_by_search(request);
}

}  // namespace gantry
