// The planner's request validation: one place for every refusal before the search.

#include "request.hpp"

#include <cmath>
#include <string>

#include "gantry/interpolation.hpp"
#include "quantities.hpp"

namespace gantry::planning {

namespace {

// A boundary value outside its limit can never be met, whatever the timing.
Status check_boundary_value(const std::vector<double>& values, const Limits& limits, int r,
                            const std::string& where) {
  for (std::size_t a = 0; a < values.size(); ++a) {
    double lo, hi;
    limits_of(limits.axes[a], r, lo, hi);
    const double x = values[a];
    if (x > hi || x < lo) {
      return {ErrorCode::kInfeasible,
              where + " " + quantity_name(r) + " of axis " + axis_name(static_cast<int>(a)) +
                  " is " + fmt(x) + " " + quantity_unit(r) + ", beyond its limit " +
                  quantity_symbol(r) + (x > hi ? "_max = " : "_min = ") + fmt(x > hi ? hi : lo) +
                  " " + quantity_unit(r) + "; no timing can meet it"};
    }
  }
  return {};
}

// A value sitting exactly on its limit while the next derivative pushes it beyond is just as
// impossible (at the start the next derivative acts forwards in time, at the end backwards).
Status check_boundary_push(const BoundaryState& s, const Limits& limits, int axes, bool at_start,
                           const std::string& where) {
  for (int a = 0; a < axes; ++a) {
    for (int r = 1; r <= 2; ++r) {
      const double x = value_or_zero(r == 1 ? s.velocity : s.acceleration, a);
      const std::vector<double>& next_v = r == 1 ? s.acceleration : s.jerk;
      if (next_v.empty()) continue;
      const double next = at_start ? next_v[a] : -next_v[a];
      double lo, hi;
      limits_of(limits.axes[a], r, lo, hi);
      if ((x == hi && next > 0.0) || (x == lo && next < 0.0)) {
        return {ErrorCode::kInfeasible,
                where + " " + quantity_name(r) + " of axis " + axis_name(a) + " is at its limit " +
                    fmt(x) + " " + quantity_unit(r) + " while the " + where + " " +
                    quantity_name(r + 1) + " " + fmt(next_v[a]) + " drives it beyond " +
                    quantity_symbol(r) + (x == hi ? "_max" : "_min")};
      }
    }
  }
  return {};
}

bool nonzero(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration, &s.jerk}) {
    for (double x : *v) {
      if (x != 0.0) return true;
    }
  }
  return false;
}

}  // namespace

Status validate_request(const PlanRequest& r, int axes) {
  if (axes < 1) return {ErrorCode::kDimensionMismatch, "via points have no axis"};
  if (r.via_points.rows() < 2) {
    return {ErrorCode::kTooFewViaPoints,
            "a job needs at least 2 via points, it has " + std::to_string(r.via_points.rows())};
  }
  if (Status s = validate_limits(r.limits, axes); !s) return s;
  if (r.options.max_evaluations < 1) {
    return {ErrorCode::kBadInput,
            "max_evaluations must be at least 1, got " + std::to_string(r.options.max_evaluations)};
  }
  if (r.options.extra_virtual_points < 0 || r.options.extra_virtual_points > 64) {
    return {ErrorCode::kBadInput, "extra_virtual_points must be within 0..64, got " +
                                      std::to_string(r.options.extra_virtual_points)};
  }
  if (!(r.options.feasibility_tolerance >= 0.0) || r.options.feasibility_tolerance > 1e-3) {
    return {ErrorCode::kBadInput, "feasibility_tolerance must be within 0..1e-3, got " +
                                      fmt(r.options.feasibility_tolerance)};
  }
  if (r.options.window_segments < 3 || r.options.window_segments > 64) {
    return {ErrorCode::kBadInput,
            "window_segments must be within 3..64 (a 5455 window needs 3), got " +
                std::to_string(r.options.window_segments)};
  }
  if (r.options.search_chunk_segments < 0) {
    return {ErrorCode::kBadInput,
            "search_chunk_segments must be at least 0 (0: one windowed search of the whole job), "
            "got " +
                std::to_string(r.options.search_chunk_segments)};
  }
  if (r.options.max_windowed_refine_evaluations < 0) {
    return {ErrorCode::kBadInput,
            "max_windowed_refine_evaluations must be at least 0 (0: no budget of its own), got " +
                std::to_string(r.options.max_windowed_refine_evaluations)};
  }
  if (r.repetitions < 1) {
    return {ErrorCode::kBadInput,
            "repetitions must be at least 1, got " + std::to_string(r.repetitions)};
  }
  const struct {
    const std::vector<double>& v;
    const char* name;
  } cyc[] = {{r.cycle_jerk, "cycle jerk"},
             {r.cycle_velocity, "cycle velocity"},
             {r.cycle_acceleration, "cycle acceleration"}};
  for (const auto& c : cyc) {
    if (!c.v.empty() && static_cast<int>(c.v.size()) != axes) {
      return {ErrorCode::kDimensionMismatch, std::string(c.name) + " has " +
                                                 std::to_string(c.v.size()) + " values for " +
                                                 std::to_string(axes) + " axes"};
    }
    for (double x : c.v) {
      if (!std::isfinite(x)) {
        return {ErrorCode::kBadBoundary, std::string(c.name) + " is not finite"};
      }
    }
  }
  return {};
}

Result<JobEnds> check_job(const PlanRequest& request, const Eigen::MatrixXd& via) {
  const Method m = request.method;
  const int axes = static_cast<int>(request.via_points.cols());
  const int points = static_cast<int>(request.via_points.rows());
  const bool cyclic = request.repetitions > 1;

  // The boundary states of every cycle kind.
  JobEnds ends{request.start, request.end, {}};
  if (cyclic) {
    if (!can_impose_start_jerk(m) || !can_impose_end_jerk(m)) {
      return Error{ErrorCode::kBoundaryNotImposable,
                   std::string("a cyclic job needs the jerk imposed at both ends of a cycle to "
                               "keep it continuous across cycle boundaries; method ") +
                       to_string(m) + " cannot impose it at " +
                       (can_impose_start_jerk(m) ? "the end" : "the start") + "; use 5455"};
    }
    if (!(request.via_points.row(0) - request.via_points.row(points - 1)).isZero(0.0)) {
      return Error{ErrorCode::kBadInput,
                   "a cyclic job must end where it starts (its first and last via points "
                   "differ), so that the next cycle can follow"};
    }
    ends.boundary.velocity = request.cycle_velocity;
    ends.boundary.acceleration = request.cycle_acceleration;
    ends.boundary.jerk =
        request.cycle_jerk.empty() ? std::vector<double>(axes, 0.0) : request.cycle_jerk;
    if (ends.first_start.jerk.empty()) ends.first_start.jerk.assign(axes, 0.0);
    if (ends.last_end.jerk.empty()) ends.last_end.jerk.assign(axes, 0.0);
  }

  // Shapes and finiteness of the boundary states, and whether the method can impose them.
  {
    const std::vector<double> ones(via.rows() - 1, 1.0);
    if (Status s = validate_interpolation(m, via, ones, ends.first_start,
                                          cyclic ? ends.boundary : ends.last_end);
        !s) {
      return s;
    }
    if (cyclic) {
      if (Status s = validate_interpolation(m, via, ones, ends.boundary, ends.last_end); !s) {
        return s;
      }
    }
  }
  // Boundary values the limits exclude.
  {
    const struct {
      const BoundaryState& s;
      const char* name;
      bool at_start;
      bool cycle;
    } checks[] = {{ends.first_start, "start", true, false},
                  {ends.last_end, "end", false, false},
                  {ends.boundary, "cycle boundary", true, true},
                  {ends.boundary, "cycle boundary", false, true}};
    for (const auto& e : checks) {
      if (!cyclic && e.cycle) continue;
      if (Status s = check_boundary_value(e.s.velocity, request.limits, 1, e.name); !s) return s;
      if (Status s = check_boundary_value(e.s.acceleration, request.limits, 2, e.name); !s) {
        return s;
      }
      if (Status s = check_boundary_value(e.s.jerk, request.limits, 3, e.name); !s) return s;
      if (Status s = check_boundary_push(e.s, request.limits, axes, e.at_start, e.name); !s) {
        return s;
      }
    }
  }
  bool moves = false;
  for (int i = 1; i < points && !moves; ++i) {
    moves = !(request.via_points.row(i) - request.via_points.row(0)).isZero(0.0);
  }
  if (!moves && !nonzero(ends.first_start) && !nonzero(ends.last_end) && !nonzero(ends.boundary)) {
    return Error{ErrorCode::kBadInput,
                 "all via points coincide and the job starts and ends at rest: there is no "
                 "motion to plan"};
  }
  return ends;
}

}  // namespace gantry::planning
