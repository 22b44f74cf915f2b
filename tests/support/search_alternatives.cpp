#include "search_alternatives.hpp"

#include <algorithm>

namespace gantry::bench {

namespace {

void forward_difference_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                           void* data) {
  if (grad == nullptr) {
    planning::Optimiser::exact_constraints_cb(m, result, n, x, grad, data);
    return;
  }
  auto* self = static_cast<planning::Optimiser*>(data);
  std::vector<double> xv(x, x + n);
  if (!self->can_spend(static_cast<int>(n) + 1)) {
    self->mark_exhausted();
    std::fill(result, result + m, 0.0);
    std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
    self->stop_run();
    return;
  }
  if (!self->evaluate(xv, result)) {
    std::fill(result, result + m, 1.0);
    self->stop_run();
    return;
  }
  std::vector<double> g1(m);
  constexpr double h = 1e-7;
  for (unsigned j = 0; j < n; ++j) {
    const double keep = xv[j];
    const bool backwards = keep + h > self->problem().upper_bound(static_cast<int>(j));
    xv[j] = backwards ? keep - h : keep + h;
    if (!self->evaluate(xv, g1.data())) {
      self->stop_run();
      return;
    }
    for (unsigned i = 0; i < m; ++i) {
      const double d = (g1[i] - result[i]) / h;
      grad[static_cast<std::size_t>(i) * n + j] = backwards ? -d : d;
    }
    xv[j] = keep;
  }
}

}  // namespace

const planning::JacobianSource& forward_difference_jacobian() {
  static const planning::JacobianSource source{&forward_difference_cb,
                                               [](int variables) { return variables + 1; }};
  return source;
}

std::vector<double> coordinate_descent(planning::Optimiser& opt, std::vector<double> x,
                                       int max_evaluations) {
  TimingModel& p = opt.problem();
  const int n = p.segments();
  const int stop_at = std::min(opt.budget(), p.evaluations() + max_evaluations);
  if (!opt.evaluate(x, nullptr)) return x;
  double f = p.tight_scale() * p.total_time(x);
  std::vector<int> order(n);
  std::vector<double> ratio(n), step(n, 0.5);
  for (int k = 0; k < n; ++k) {
    order[k] = k;
    ratio[k] = p.segment_ratio(k);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return ratio[a] > ratio[b]; });
  const double tight = ratio[order.front()];
  std::vector<double> y;
  while (p.evaluations() < stop_at) {
    bool improved = false;
    for (int k : order) {
      const double first = ratio[k] >= 0.99 * tight ? 1.0 : -1.0;
      bool accepted = false;
      for (double dir : {first, -first}) {
        if (p.evaluations() >= stop_at) break;
        y = x;
        y[k] = std::clamp(y[k] + dir * step[k], p.lower_bound(k), p.upper_bound(k));
        if (!opt.evaluate(y, nullptr)) return x;
        const double fy = p.tight_scale() * p.total_time(y);
        if (fy < f) {
          f = fy;
          x = y;
          step[k] = std::min(1.0, 1.5 * step[k]);
          accepted = improved = true;
          break;
        }
      }
      if (!accepted) step[k] *= 0.5;
      if (p.evaluations() >= stop_at) break;
    }
    if (!improved) break;
  }
  return x;
}

Result<Plan> plan_with(const PlanRequest& request, const planning::SearchVariants& variants) {
  if (request.repetitions != 1 || request.via_points.rows() < min_via_points(request.method) ||
      request.options.extra_virtual_points != 0) {
    return Error{ErrorCode::kBadInput, "plan_with: only jobs without cycles or virtual via points"};
  }
  auto r = planning::plan_job(request.method, request.via_points, {}, request.start, request.end,
                              request.limits, request.options, request.options.max_evaluations,
                              variants);
  if (!r) return r.error();
  Plan plan;
  plan.method = request.method;
  plan.trajectory = std::move(r.value().trajectory);
  plan.via_points = std::move(r.value().via_points);
  plan.durations = std::move(r.value().durations);
  plan.evaluations = r.value().evaluations;
  plan.budget_exhausted = r.value().exhausted;
  plan.cycle_first_segment = {0};
  plan.metrics = compute_metrics(plan.trajectory);
  return plan;
}

}  // namespace gantry::bench
