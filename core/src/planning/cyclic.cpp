// Cyclic jobs: every cycle boundary passes with the same state, so the first, middle and last
// cycle differ only in their boundary jerk; each kind is planned once, then laid out R times
// over or (lay_out false) kept once with R (Plan::cycle_kinds).

#include "cyclic.hpp"

#include <algorithm>

#include "gantry/cycle_walk.hpp"
#include "gantry/metrics.hpp"
#include "plan_job.hpp"

namespace gantry::planning {

namespace {

// The compact plan (lay_out false): each kind once, the metrics of all R cycles from theirs
// (the middle one's time and jerk integral R - 2 times over, peaks the largest).
void keep_kinds(const PlanRequest& request, JobPlan* middle, JobPlan& first, JobPlan& last,
                const std::vector<int>& virtual_rows, Plan& plan) {
  const int R = request.repetitions;
  plan.via_points = first.via_points;
  plan.durations = first.durations;
  plan.virtual_rows = virtual_rows;
  plan.metrics = compute_metrics(first.trajectory);
  if (middle) {
    Metrics m = compute_metrics(middle->trajectory);
    m.duration *= R - 2;
    m.jerk_integral_total *= R - 2;
    for (double& i : m.jerk_integral) i *= R - 2;
    plan.metrics = merge_metrics(plan.metrics, m);
  }
  plan.metrics = merge_metrics(plan.metrics, compute_metrics(last.trajectory));
  plan.cycle_kinds.push_back(std::move(first.trajectory));
  if (middle) plan.cycle_kinds.push_back(std::move(middle->trajectory));
  plan.cycle_kinds.push_back(std::move(last.trajectory));
  plan.metrics.duration = cycles_duration(plan);
}

}  // namespace

Status plan_cyclic(const PlanRequest& request, const Eigen::MatrixXd& via,
                   const std::vector<int>& virtual_rows, const JobEnds& ends, Plan& plan) {
  const Method m = request.method;
  const int axes = static_cast<int>(via.cols());
  const int budget = request.options.max_evaluations;
  const int R = request.repetitions;
  const int kinds = R == 2 ? 2 : 3;
  const int share = std::max(1, budget / kinds);
  auto first = plan_job(m, via, virtual_rows, ends.first_start, ends.boundary, request.limits,
                        request.options, share);
  if (!first) return first.error();
  Result<JobPlan> middle = first;
  if (R > 2) {
    middle = plan_job(m, via, virtual_rows, ends.boundary, ends.boundary, request.limits,
                      request.options, share);
    if (!middle) return middle.error();
  }
  auto last = plan_job(m, via, virtual_rows, ends.boundary, ends.last_end, request.limits,
                       request.options, std::max(1, budget - share * (kinds - 1)));
  if (!last) return last.error();

  plan.evaluations = first.value().evaluations + last.value().evaluations +
                     (R > 2 ? middle.value().evaluations : 0);
  plan.budget_exhausted =
      first.value().exhausted || last.value().exhausted || (R > 2 && middle.value().exhausted);
  if (!request.options.lay_out) {
    keep_kinds(request, R > 2 ? &middle.value() : nullptr, first.value(), last.value(),
               virtual_rows, plan);
    for (std::size_t k = 0; k < plan.cycle_kinds.size(); ++k) {
      if (Status s = check_limits(plan.cycle_kinds[k], request.limits,
                                  request.options.feasibility_tolerance);
          !s) {
        const char* kind = k == 0 ? "first" : k + 1 == plan.cycle_kinds.size() ? "last" : "middle";
        return {ErrorCode::kInfeasible, std::string("internal: the cyclic plan's ") + kind +
                                            " cycle fails its final check: " + s.message()};
      }
    }
    return {};
  }

  std::vector<const JobPlan*> order;
  order.push_back(&first.value());
  for (int c = 1; c + 1 < R; ++c) order.push_back(&middle.value());
  order.push_back(&last.value());

  const int seg = static_cast<int>(via.rows()) - 1;
  std::vector<double> durations;
  std::vector<int> degrees;
  plan.via_points.resize(static_cast<Eigen::Index>(R) * seg + 1, axes);
  for (int c = 0; c < R; ++c) {
    const JobPlan& j = *order[c];
    plan.cycle_first_segment.push_back(c * seg);
    for (int k = 0; k < seg; ++k) {
      durations.push_back(j.durations[k]);
      degrees.push_back(j.trajectory.degree(k));
    }
    plan.via_points.block(static_cast<Eigen::Index>(c) * seg, 0, seg + 1, axes) = j.via_points;
    for (int row : virtual_rows) plan.virtual_rows.push_back(c * seg + row);
  }
  plan.trajectory.reset(axes, durations, degrees);
  for (int c = 0; c < R; ++c) {
    for (int k = 0; k < seg; ++k) {
      for (int a = 0; a < axes; ++a) {
        std::copy_n(order[c]->trajectory.coefficients(k, a), poly::kCoefficients,
                    plan.trajectory.coefficients(c * seg + k, a));
      }
    }
  }
  plan.durations = std::move(durations);
  if (Status s =
          check_limits(plan.trajectory, request.limits, request.options.feasibility_tolerance);
      !s) {
    return {ErrorCode::kInfeasible,
            "internal: the cyclic plan fails its final check: " + s.message()};
  }
  return {};
}

}  // namespace gantry::planning
