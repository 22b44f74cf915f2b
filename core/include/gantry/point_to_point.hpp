#pragma once
// Rest-to-rest point-to-point moves without search (docs/planning.md, "Point-to-point moves").
//
// Every axis gets its jerk-limited optimum, the S-curve (s_curve.hpp): the slowest axis (the
// lead) its own, every other axis either the lead's scaled to its own displacement (if that
// keeps it within its limits; the path is then straight) or its own S-curve stretched in time
// to the lead's duration. For 445 / 545 / 5455 each profile is averaged over a sliding window
// of width jerk_ramp x T*: the jerk steps become linear ramps (the jerk is continuous and zero
// at both ends), no derivative can exceed the peak it averages, and the move lasts exactly
// jerk_ramp x T* longer. Such a profile is piecewise quartic with continuous velocity,
// acceleration and jerk: exactly the method's interpolation through via points at its knots (the
// instants where a jerk ramp of any axis starts or ends) with its positions there, the inner ones
// the plan's virtual via points. Its polynomials are written from the profiles' derivatives
// rather than solved for (better conditioned at extreme limit ratios). For 434 the S-curves are
// taken as they are. Last, the exact extrema scale the timing to tightness, which makes the plan
// faster still where the averaging left every peak below its limit, and check it.
//
// A 3-point move whose middle point lies on the chord and whose axes all follow the lead passes
// it on the way (a knot at that instant). Any other 3-point move is planned both by the search
// and as two such moves with a stop at the middle point, and the faster plan is returned.

#include "gantry/planner.hpp"

namespace gantry {

// Whether plan_time_optimal() hands `request` to plan_point_to_point(): 2 or 3 via points, one
// repetition, at rest at both ends, no extra virtual points asked for, and well-formed (a
// malformed request goes to the search, which names what is wrong).
bool is_point_to_point(const PlanRequest& request);

// Plans a request for which is_point_to_point() holds (docs/planning.md).
Result<Plan> plan_point_to_point(const PlanRequest& request);

}  // namespace gantry
