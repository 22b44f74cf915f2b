// The job-level orchestration of one interpolation job. Phases, all counted against the budget:
//  0. Only with boundary values (no exact time scaling): a feasible starting point, from the
//     rest-to-rest plan's shape with shortened end segments, a scan of the common scale and,
//     failing that, a min-max SLSQP on the largest constraint value.
//  1. Segment equalisation (rest to rest).
//  2. SLSQP with the exact Jacobian for jobs up to max_refined_variables and
//     max_refined_segments (several starts with virtual via points); larger rest-to-rest jobs
//     get the bounded smoothed L-BFGS search instead.
// Then the best point is rebuilt and verified with the exact extrema.

#include "plan_job.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

namespace gantry::planning {

namespace {

// Restarts of the min-max phase when no start was made feasible.
constexpr int kFeasibilityRestarts = 16;

std::vector<double> smoothed_search(Optimiser& opt, std::vector<double> x, int max_evaluations) {
  return opt.smooth_descent(std::move(x), max_evaluations);
}

}  // namespace

Result<JobPlan> plan_job(Method method, const Eigen::MatrixXd& via,
                         const std::vector<int>& virtual_rows, const BoundaryState& start,
                         const BoundaryState& end, const Limits& limits, const PlanOptions& options,
                         int budget, const SearchVariants& variants) {
  // Boundary values break the time scaling; the rest-to-rest plan of the same via points
  // (cheap, always feasible) is then the starting shape: its durations already suit the
  // geometry, and only the segments near the ends have to adapt to the boundary values.
  std::vector<double> T0 = initial_durations(via, limits);
  Eigen::MatrixXd via0 = via;
  int rest_evaluations = 0;
  const bool rest = is_rest(start) && is_rest(end);
  if (!rest && budget >= 8) {
    auto r = plan_job(method, via, virtual_rows, BoundaryState{}, BoundaryState{}, limits, options,
                      budget / 4, variants);
    if (r) {
      T0 = r.value().durations;
      via0 = r.value().via_points;
      rest_evaluations = r.value().evaluations;
    }
  }
  budget -= rest_evaluations;
  TimingProblem problem;
  if (Status s = problem.setup(method, via0, virtual_rows, start, end, limits, T0); !s) return s;
  problem.set_executor(options.executor);  // the same plan with any executor
  // One evaluation is kept back for rebuilding the best plan at the end.
  Optimiser opt(problem, budget - 1,
                variants.jacobian != nullptr ? *variants.jacobian : exact_jacobian());
  opt.prune_inactive_constraints(virtual_rows.empty());

  std::vector<double> x = problem.initial_variables();
  const int n = problem.segments();
  const bool can_refine = options.max_refined_variables > 0 &&
                          problem.variables() <= options.max_refined_variables &&
                          problem.segments() <= options.max_refined_segments;
  if (!problem.scalable()) {
    // Not a pure time scaling: look for a feasible point along the common scale first, and
    // if there is none, let SLSQP start from the least violating one: it restores
    // feasibility by moving the durations individually (and the virtual via points).
    // A boundary velocity or acceleration mostly needs a shorter segment at its end (to get
    // rid of it quickly) than the rest-to-rest shape has: candidate shapes with the end
    // segments 1, 2, 4, ... 32 times shorter. First a cheap scan of the common scale of each;
    // only if none is feasible, the min-max phase from each candidate's least violating scale.
    std::vector<std::vector<double>> candidates;
    for (double shrink = 1.0; shrink > 0.02; shrink *= 0.5) {
      std::vector<double> y = x;
      if (!is_rest(start)) y[0] += std::log(shrink);
      if (!is_rest(end)) y[n - 1] += std::log(shrink);
      candidates.push_back(y);
    }
    bool feasible = false;
    for (std::vector<double>& y : candidates) {
      if (feasible || !opt.error().is_ok() || opt.exhausted()) break;
      feasible = opt.feasible_shift(y);
    }
    for (std::size_t i = 0; i < candidates.size() && can_refine && !feasible; ++i) {
      if (!opt.error().is_ok() || opt.exhausted()) break;
      std::vector<double> y =
          opt.restore_feasibility(candidates[i], (budget - problem.evaluations()) / 4);
      if (opt.error().is_ok()) feasible = opt.feasible_shift(y);
    }
    // The min-max phase converges to local minima of the largest violation too (every peak
    // is only piecewise smooth in x): restarts from deterministic perturbations of the least
    // violating point seen so far. Each costs tens of evaluations with exact gradients.
    std::mt19937 rng(19950213);
    std::uniform_real_distribution<double> jitter(-1.0, 1.0);
    for (int s = 0; s < kFeasibilityRestarts && can_refine && !feasible; ++s) {
      if (!opt.error().is_ok() || opt.exhausted()) break;
      std::vector<double> y = opt.least_violating();
      if (y.empty()) break;
      for (int i = 0; i < problem.variables(); ++i) y[i] += (i < n ? 0.7 : 0.1) * jitter(rng);
      y = opt.restore_feasibility(y, (budget - problem.evaluations()) / 8);
      if (opt.error().is_ok()) feasible = opt.feasible_shift(y);
    }
    x = candidates.front();
    if (!opt.error().is_ok()) return opt.error();
    if (!opt.best().found()) {
      if (opt.exhausted()) {
        return Error{ErrorCode::kBudgetExhausted, "the evaluation budget (" +
                                                      std::to_string(options.max_evaluations) +
                                                      ") ran out before any plan met the limits"};
      }
      // Report what stays violated at the least violating point tried.
      (void)problem.evaluate(x, nullptr);
      const Status why = check_limits(problem.trajectory(), limits, 0.0);
      return Error{ErrorCode::kInfeasible,
                   "no timing found that meets the limits with the given boundary states; the "
                   "closest plan tried: " +
                       (why.is_ok() ? std::string("(none)") : why.message())};
    }
    x = opt.best().x;
  }
  // 434 keeps its full equalisation: on the stable cubic chain it converges, and its plan is the
  // windowed mode's estimate, which the windowed smoothed search is sensitive to.
  if (problem.scalable()) {
    x = opt.equalise(x, std::clamp(budget / 4, 1, 60),
                     can_refine && method != Method::k434 ? kEqualiseLeastGain : 0.0);
  }
  if (problem.scalable() && !can_refine && options.max_large_job_evaluations > 0) {
    const LongJobSearch search =
        variants.long_job_search != nullptr ? variants.long_job_search : &smoothed_search;
    x = search(opt, x, options.max_large_job_evaluations);
  }
  if (opt.error().is_ok() && can_refine && opt.best().found()) {
    // Free virtual via points make the problem multi-modal, and a start that is symmetric (a
    // point-to-point move split evenly) keeps SLSQP on the symmetric, often worse, branch:
    // such jobs get three more starts from deterministic perturbations of the first result.
    const int starts = virtual_rows.empty() ? 1 : std::max(1, options.virtual_point_starts);
    const std::vector<double> first = opt.best().x;
    std::mt19937 rng(20120705);
    std::uniform_real_distribution<double> jitter(-1.0, 1.0);
    for (int s = 0; s < starts && opt.error().is_ok() && !opt.exhausted(); ++s) {
      std::vector<double> y = first;
      if (s > 0) {
        for (int i = 0; i < problem.variables(); ++i) {
          y[i] += (i < n ? 0.4 : 0.1) * jitter(rng);
        }
        if (problem.scalable()) {
          if (!opt.evaluate(y, nullptr)) break;
          const double lambda = problem.tight_scale();
          if (!(lambda > 0.0) || !std::isfinite(lambda)) continue;
          for (int k = 0; k < n; ++k) y[k] += std::log(lambda);
        } else if (!opt.feasible_shift(y)) {
          continue;
        }
      }
      const int remaining = budget - problem.evaluations();
      y = opt.refine(y, remaining / (starts - s));
      if (!problem.scalable() && opt.error().is_ok()) {
        // SLSQP may stop a hair outside; the common scale pulls its last point back in.
        (void)opt.feasible_shift(y);
      }
    }
  }
  if (!opt.error().is_ok()) return opt.error();
  if (!opt.best().found()) {
    return Error{ErrorCode::kBudgetExhausted, "the evaluation budget (" +
                                                  std::to_string(options.max_evaluations) +
                                                  ") ran out before any plan met the limits"};
  }

  // Rebuild the best plan and verify it with the exact extrema. A rest-to-rest plan is scaled
  // to tightness, so rounding may put a peak a few ulps above its limit: lengthen it by that.
  std::vector<double> xb = opt.best().x;
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (Status s = problem.evaluate(xb, nullptr); !s) return s;
    if (check_limits(problem.trajectory(), limits, 0.25 * options.feasibility_tolerance)) break;
    for (int k = 0; k < n; ++k) xb[k] += 1e-12 * std::pow(10.0, attempt);
  }
  if (Status s = check_limits(problem.trajectory(), limits, options.feasibility_tolerance); !s) {
    return Error{ErrorCode::kInfeasible,
                 "internal: the best plan fails its final check: " + s.message()};
  }
  JobPlan out;
  out.trajectory = problem.trajectory();
  out.via_points = problem.via_points();
  out.durations = problem.durations();
  out.evaluations = problem.evaluations() + rest_evaluations;
  out.exhausted = opt.exhausted() || opt.capped();
  return out;
}

}  // namespace gantry::planning
