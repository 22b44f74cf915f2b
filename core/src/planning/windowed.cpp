// The windowed planning mode: an estimate of the durations and junction states, the search
// phases of optimiser.hpp on the windowed problem, and the rebuild and exact check of every
// window.

#include "windowed.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "chunked_estimate.hpp"
#include "lookahead_estimate.hpp"
#include "windowed_problem.hpp"

namespace gantry::planning {

namespace {

bool rest_state(const BoundaryState& s) { return is_rest(s); }

// Below this budget kAuto leaves a job to the global planner.
constexpr int kLeastWindowedBudget = 200;

}  // namespace

std::vector<int> window_bounds(Method method, int segments, int window_segments) {
  const int least_last = min_via_points(method == Method::k545 ? Method::k545 : Method::k5455) - 1;
  const int w = window_segments;  // at least 3 (validate_request)
  if (w < 3 || segments < w + least_last) return {};
  std::vector<int> b = {0};
  for (int k = w; segments - k >= least_last; k += w) b.push_back(k);
  b.push_back(segments);
  return b;
}

Method window_method(Method method, int w, int windows) {
  return method == Method::k545 && w + 1 == windows ? Method::k545 : Method::k5455;
}

Status build_window(Method method, const Eigen::MatrixXd& via, std::span<const double> durations,
                    const std::vector<int>& bounds, const std::vector<BoundaryState>& states, int w,
                    Interpolator& solver, Trajectory& out) {
  const int windows = static_cast<int>(bounds.size()) - 1;
  const int b0 = bounds[w], len = bounds[w + 1] - b0;
  const Method m = window_method(method, w, windows);
  if (can_impose_end_jerk(m)) {
    // No copy of the states: a consumer that streams window by window allocates nothing here.
    return solver.build(m, via.middleRows(b0, len + 1), durations.subspan(b0, len), states[w],
                        states[w + 1], out);
  }
  BoundaryState end = states[w + 1];
  end.jerk.clear();
  return solver.build(m, via.middleRows(b0, len + 1), durations.subspan(b0, len), states[w], end,
                      out);
}

Status build_windows(Method method, const Eigen::MatrixXd& via, std::span<const double> durations,
                     const std::vector<int>& bounds, const std::vector<BoundaryState>& states,
                     const Limits& limits, double tolerance, bool lay_out, Trajectory& whole,
                     Metrics& metrics) {
  const int W = static_cast<int>(bounds.size()) - 1;
  metrics = Metrics{};
  Interpolator solver;
  Trajectory piece;
  std::vector<int> degrees;
  std::vector<double> coefficients;  // per segment, per axis, poly::kCoefficients
  for (int w = 0; w < W; ++w) {
    if (Status s = build_window(method, via, durations, bounds, states, w, solver, piece); !s) {
      return s;
    }
    if (Status s = check_limits(piece, limits, tolerance); !s) return s;
    if (!lay_out) {
      // Checked and measured, then dropped: the plan keeps its timing only.
      metrics = merge_metrics(metrics, compute_metrics(piece));
      continue;
    }
    for (int k = 0; k < piece.segments(); ++k) {
      degrees.push_back(piece.degree(k));
      for (int a = 0; a < piece.axes(); ++a) {
        coefficients.insert(coefficients.end(), piece.coefficients(k, a),
                            piece.coefficients(k, a) + poly::kCoefficients);
      }
    }
  }
  if (!lay_out) return {};
  const int axes = static_cast<int>(via.cols());
  whole.reset(axes, durations, degrees);
  for (int k = 0; k < whole.segments(); ++k) {
    for (int a = 0; a < axes; ++a) {
      std::copy_n(&coefficients[(static_cast<std::size_t>(k) * axes + a) * poly::kCoefficients],
                  poly::kCoefficients, whole.coefficients(k, a));
    }
  }
  return {};
}

Status check_windowing(const PlanRequest& request, int segments, std::size_t virtual_points) {
  const Method m = request.method;
  if (m != Method::k5455 && m != Method::k545) {
    return {ErrorCode::kBadInput,
            std::string("windowed planning needs a method that imposes the jerk at the start of "
                        "every window (5455, or 545 whose last window keeps its end free); ") +
                to_string(m) + " cannot"};
  }
  if (request.repetitions > 1) {
    return {ErrorCode::kBadInput, "windowed planning is for jobs of one cycle; this one has " +
                                      std::to_string(request.repetitions)};
  }
  if (virtual_points > 0 ||
      window_bounds(m, segments, request.options.window_segments).size() < 3) {
    return {ErrorCode::kBadInput,
            "windowed planning needs room for two windows of " +
                std::to_string(request.options.window_segments) + " segments and the last one's " +
                std::to_string(min_via_points(window_method(m, 1, 2)) - 1) + "; the job has " +
                std::to_string(segments - static_cast<int>(virtual_points)) + " segments"};
  }
  return {};
}

bool windowing_pays(Method method, int segments, const BoundaryState& start,
                    const BoundaryState& end, const PlanOptions& options) {
  if (method != Method::k5455 && method != Method::k545) return false;
  if (!rest_state(start) || !rest_state(end)) return false;
  // A budget too small for an estimate and a search is the global planner's.
  if (options.max_evaluations < kLeastWindowedBudget) return false;
  return window_bounds(method, segments, options.window_segments).size() > 2;
}

namespace {

// The search of a set-up problem from its initial variables within `budget` evaluations:
// equalisation, then SLSQP where the problem is small enough, else the smoothed search. Its
// best point, or why there is none; `exhausted` says whether the budget stopped it.
Result<std::vector<double>> search(WindowedProblem& problem, const PlanOptions& options, int budget,
                                   bool& exhausted) {
  // SLSQP within the same bounds as the global planner's (its dense subproblem grows with the
  // cube of the variables; the junction states count).
  const bool can_refine = options.max_refined_variables > 0 &&
                          problem.variables() <= options.max_refined_variables &&
                          problem.segments() <= options.max_refined_segments;
  // One evaluation is kept back for the rebuild at the end. A short job's search may have a
  // budget of its own (equalisation and SLSQP together).
  const int cap = options.max_windowed_refine_evaluations;
  Optimiser opt(problem, can_refine && cap > 0 ? std::min(budget, cap + 1) - 1 : budget - 1);
  std::vector<double> x = problem.initial_variables();
  if (!problem.scalable()) {
    if (!opt.feasible_shift(x) && !opt.best().found()) {
      if (!opt.error().is_ok()) return opt.error();
      return Error{ErrorCode::kInfeasible,
                   "no common scale of the windowed estimate meets the limits with the given "
                   "boundary states"};
    }
  } else {
    x = opt.equalise(x, std::clamp(budget / 4, 1, 60), can_refine ? kEqualiseLeastGain : 0.0);
  }
  if (opt.error().is_ok() && opt.best().found()) {
    x = opt.best().x;
    if (can_refine) {
      x = opt.refine(x, budget - problem.evaluations());
      if (!problem.scalable() && opt.error().is_ok()) (void)opt.feasible_shift(x);
    } else if (problem.scalable() && options.max_large_job_evaluations > 0) {
      x = opt.smooth_descent(x, options.max_large_job_evaluations);
    }
  }
  if (!opt.error().is_ok()) return opt.error();
  if (!opt.best().found()) {
    return Error{ErrorCode::kBudgetExhausted, "the evaluation budget (" +
                                                  std::to_string(options.max_evaluations) +
                                                  ") ran out before any windowed plan met the "
                                                  "limits"};
  }
  exhausted = opt.exhausted() || opt.capped();
  return opt.best().x;
}

// Rebuilds every window of the problem's point xb and checks it with the exact extrema; a
// plan scaled to tightness may sit a few ulps above a limit, which lengthening by that removes.
Result<WindowedJob> rebuild_and_verify(const WindowedProblem& problem, Method method,
                                       const Eigen::MatrixXd& via, const Limits& limits,
                                       const PlanOptions& options, std::vector<double> xb,
                                       int evaluations, bool exhausted) {
  const int n = static_cast<int>(via.rows()) - 1;
  WindowedJob out;
  out.bounds = problem.bounds();
  Status verdict;
  int attempts = 0;
  for (int attempt = 0; attempt < 8; ++attempt) {
    ++attempts;
    problem.decode(xb, out.job.durations, out.states);
    verdict = build_windows(method, via, out.job.durations, out.bounds, out.states, limits,
                            0.25 * options.feasibility_tolerance, options.lay_out,
                            out.job.trajectory, out.metrics);
    if (verdict.is_ok()) break;
    if (verdict.code() != ErrorCode::kInfeasible) return verdict;
    for (int k = 0; k < n; ++k) xb[k] += 1e-12 * std::pow(10.0, attempt);
  }
  if (!verdict) {
    return Error{ErrorCode::kInfeasible,
                 "internal: the best windowed plan fails its final check: " + verdict.message()};
  }
  if (options.lay_out) {
    if (Status s = check_limits(out.job.trajectory, limits, options.feasibility_tolerance); !s) {
      return Error{ErrorCode::kInfeasible,
                   "internal: the best windowed plan fails its final check: " + s.message()};
    }
  }
  out.duration = 0.0;
  for (double T : out.job.durations) out.duration += T;
  out.job.via_points = via;
  out.job.evaluations = evaluations + attempts;
  out.job.exhausted = exhausted;
  return out;
}

// The search from an estimate: durations T0 and, at every junction j, states[j].
Result<WindowedJob> plan_from_estimate(Method method, const Eigen::MatrixXd& via,
                                       const BoundaryState& start, const BoundaryState& end,
                                       const Limits& limits, const PlanOptions& options, int budget,
                                       std::vector<int> bounds, const std::vector<double>& T0,
                                       const std::vector<BoundaryState>& states,
                                       int estimate_evaluations) {
  WindowedProblem problem;
  if (Status s =
          problem.setup(method, via, bounds, start, end, limits, T0, states, options.executor);
      !s) {
    return s;
  }
  bool exhausted = false;
  auto best = search(problem, options, budget, exhausted);
  if (!best) return best.status();
  return rebuild_and_verify(problem, method, via, limits, options, std::move(best.value()),
                            problem.evaluations() + estimate_evaluations, exhausted);
}

// One chunk's share of the chunked search: its durations and the states at its inner window
// bounds, written into the job's, and its evaluations.
struct ChunkOutcome {
  Status status;
  int evaluations = 0;
  bool exhausted = false;
};

// The search chunk by chunk (PlanOptions::search_chunk_segments): the job's windows grouped
// into chunks of about that many segments, the state at every seam between two chunks fixed
// from the estimate but following the seam's segment on either side (WindowedProblem::
// follow_ends), so that each chunk is scalable and searched alone, with its own problem and
// optimiser storage (memory O(chunk)), the chunks on the executor's threads. Afterwards every
// seam takes the state of a junction at the two chunks' durations (the geometric mean of the
// two chunks' own), and the whole job is scaled once to be exactly tight.
Result<WindowedJob> plan_in_chunks(Method method, const Eigen::MatrixXd& via,
                                   const BoundaryState& start, const BoundaryState& end,
                                   const Limits& limits, const PlanOptions& options, int budget,
                                   std::vector<int> bounds, std::vector<double> T,
                                   std::vector<BoundaryState> states, int estimate_evaluations) {
  const int n = static_cast<int>(via.rows()) - 1, W = static_cast<int>(bounds.size()) - 1;
  const int per_chunk = std::max(2, options.search_chunk_segments / options.window_segments);
  const int C = std::max(1, W / per_chunk);
  const std::vector<double> T0 = T;
  std::vector<ChunkOutcome> outcome(C);
  PlanOptions chunk_options = options;
  chunk_options.executor = nullptr;
  const auto run_chunk = [&](int c) {
    const int w0 = static_cast<int>(static_cast<long long>(W) * c / C);
    const int w1 = static_cast<int>(static_cast<long long>(W) * (c + 1) / C);
    const int k0 = bounds[w0], len = bounds[w1] - k0;
    std::vector<int> sub(bounds.begin() + w0, bounds.begin() + w1 + 1);
    for (int& b : sub) b -= k0;
    WindowedProblem problem;
    const Method m = w1 == W ? method : Method::k5455;
    ChunkOutcome& o = outcome[c];
    o.status = problem.setup(
        m, via.middleRows(k0, len + 1), std::move(sub), w0 == 0 ? start : states[w0],
        w1 == W ? end : states[w1], limits, std::span<const double>(T0).subspan(k0, len),
        std::span<const BoundaryState>(states).subspan(w0, w1 - w0 + 1), nullptr);
    if (!o.status) return;
    problem.follow_ends(w0 > 0, w1 < W);
    auto best = search(problem, chunk_options, budget, o.exhausted);
    o.evaluations = problem.evaluations();
    if (!best) {
      o.status = best.status();
      return;
    }
    std::vector<double> durations;
    std::vector<BoundaryState> chunk_states;
    problem.decode(best.value(), durations, chunk_states);
    std::copy(durations.begin(), durations.end(), T.begin() + k0);
    // Only the chunk's inner bounds: its seams are the two chunks' together (below).
    for (int w = w0 + 1; w < w1; ++w) states[w] = std::move(chunk_states[w - w0]);
  };
  const int threads = options.executor != nullptr ? options.executor->concurrency() : 1;
  const int shares = std::min(std::max(1, threads), C);
  if (shares > 1) {
    // Contiguous shares; each chunk writes only its own durations and states, so the plan is
    // the same whatever ran where.
    options.executor->parallel_for(shares, [&](int s) {
      for (int c = C * s / shares; c < C * (s + 1) / shares; ++c) run_chunk(c);
    });
  } else {
    for (int c = 0; c < C; ++c) run_chunk(c);
  }
  double chunk_evaluations = 0.0;
  bool exhausted = false;
  for (int c = 0; c < C; ++c) {
    if (!outcome[c].status) return outcome[c].status;
    const int w0 = static_cast<int>(static_cast<long long>(W) * c / C);
    const int w1 = static_cast<int>(static_cast<long long>(W) * (c + 1) / C);
    // A chunk's evaluation costs its share of one evaluation of the whole job.
    chunk_evaluations +=
        static_cast<double>(outcome[c].evaluations) * (bounds[w1] - bounds[w0]) / n;
    exhausted = exhausted || outcome[c].exhausted;
  }
  // The seams. Chunk c saw the state at a seam as state0 / G_c^r, G_c its pace (the geometric
  // mean of T / T0 over its segments), so two chunks' views differ; scaling chunk c in time by
  // mu_c (its durations by mu_c, its states by mu_c^-r) makes its pace mu_c G_c, and all views
  // agree, at every order and axis, when every chunk takes the slowest pace (mu >= 1: none is
  // made faster than its search left it, so every chunk stays within the limits).
  std::vector<double> pace(C, 1.0);
  const auto first_window = [&](int c) {
    return static_cast<int>(static_cast<long long>(W) * c / C);
  };
  for (int c = 0; c < C; ++c) {
    const int k0 = bounds[first_window(c)], k1 = bounds[first_window(c + 1)];
    double sum = 0.0;
    for (int k = k0; k < k1; ++k) sum += std::log(T[k] / T0[k]);
    pace[c] = std::exp(sum / (k1 - k0));
  }
  const double slowest = *std::max_element(pace.begin(), pace.end());
  const auto scale_state = [](BoundaryState& s, double f) {
    for (double& x : s.velocity) x *= f;
    for (double& x : s.acceleration) x *= f * f;
    for (double& x : s.jerk) x *= f * f * f;
  };
  for (int c = 0; c < C; ++c) {
    const int w0 = first_window(c), w1 = first_window(c + 1);
    const double mu = slowest / pace[c];
    for (int k = bounds[w0]; k < bounds[w1]; ++k) T[k] *= mu;
    for (int w = w0 + 1; w < w1; ++w) scale_state(states[w], 1.0 / mu);
    if (c > 0) scale_state(states[w0], 1.0 / slowest);
  }
  // One evaluation of the whole job at these durations and states gives its tight scale; the
  // common shift of the log-durations by its log is an exact time scaling (the junctions'
  // states scale with their segments).
  WindowedProblem whole;
  if (Status s = whole.setup(method, via, bounds, start, end, limits, T, states, options.executor);
      !s) {
    return s;
  }
  std::vector<double> x = whole.initial_variables();
  if (Status s = whole.evaluate(x, nullptr, nullptr); !s) return s;
  const double lambda = whole.tight_scale();
  if (!(lambda > 0.0) || !std::isfinite(lambda)) {
    return Error{ErrorCode::kInfeasible, "internal: the chunked windowed plan has no tight scale"};
  }
  for (int k = 0; k < n; ++k) x[k] += std::log(lambda);
  return rebuild_and_verify(
      whole, method, via, limits, options, std::move(x),
      estimate_evaluations + static_cast<int>(std::ceil(chunk_evaluations)) + whole.evaluations(),
      exhausted);
}

Result<std::vector<int>> bounds_of(Method method, int n, const PlanOptions& options) {
  std::vector<int> bounds = window_bounds(method, n, options.window_segments);
  if (bounds.size() < 3) {
    return Error{ErrorCode::kBadInput, "a windowed plan needs at least two windows of " +
                                           std::to_string(options.window_segments) +
                                           " segments; the job has " + std::to_string(n)};
  }
  return bounds;
}

}  // namespace

bool searches_in_chunks(int segments, const BoundaryState& start, const BoundaryState& end,
                        const PlanOptions& options) {
  const int c = options.search_chunk_segments;
  return c > 0 && segments > 2 * c && rest_state(start) && rest_state(end);
}

bool windowed_search_refines(Method method, int segments, int axes, const PlanOptions& options) {
  const int windows =
      static_cast<int>(window_bounds(method, segments, options.window_segments).size()) - 1;
  if (windows < 2) return false;
  const int variables = segments + 3 * axes * (windows - 1);
  return options.max_refined_variables > 0 && variables <= options.max_refined_variables &&
         segments <= options.max_refined_segments;
}

Result<WindowedJob> plan_windowed(Method method, const Eigen::MatrixXd& via,
                                  const BoundaryState& start, const BoundaryState& end,
                                  const Limits& limits, const PlanOptions& options, int budget,
                                  const JobPlan& estimate) {
  const int n = static_cast<int>(via.rows()) - 1;
  auto bounds = bounds_of(method, n, options);
  if (!bounds) return bounds.status();
  const int W = static_cast<int>(bounds.value().size()) - 1;
  if (static_cast<int>(estimate.durations.size()) != n || estimate.trajectory.segments() != n) {
    return Error{ErrorCode::kDimensionMismatch, "internal: the estimate is of another job"};
  }
  std::vector<BoundaryState> states(W + 1);
  for (int j = 1; j < W; ++j) states[j] = state_at_knot(estimate.trajectory, bounds.value()[j]);
  return plan_from_estimate(method, via, start, end, limits, options, budget,
                            std::move(bounds.value()), estimate.durations, states, 0);
}

Result<WindowedJob> plan_windowed(Method method, const Eigen::MatrixXd& via,
                                  const BoundaryState& start, const BoundaryState& end,
                                  const Limits& limits, const PlanOptions& options, int budget) {
  const int n = static_cast<int>(via.rows()) - 1;
  auto b = bounds_of(method, n, options);
  if (!b) return b.status();
  std::vector<int> bounds = std::move(b.value());
  const int W = static_cast<int>(bounds.size()) - 1;

  // The estimate: the 434 plan of the same via points (434's cubic chain is a stable spline,
  // so its plan is cheap and good at any length), given a quarter of the budget: its
  // durations, and at every junction its velocity, acceleration and the mean of its two jerks.
  // With too small a budget for that, the 434 interpolation of the initial shape.
  int estimate_evaluations = 0;
  std::vector<double> T0;
  std::vector<BoundaryState> states(W + 1);
  if (lookahead_estimates(n, options) && rest_state(start) && rest_state(end)) {
    // Long jobs: no search for the estimate, the durations from the geometry.
    auto e = lookahead_estimate(via, start, end, limits, bounds);
    if (!e) return e.status();
    T0 = std::move(e.value().durations);
    states = std::move(e.value().states);
    estimate_evaluations = e.value().evaluations;
  } else if (chunks_estimate(n, options)) {
    // Long jobs: the same estimate from overlapping chunks, in O(chunk) memory.
    auto e = chunked_estimate(via, start, end, limits, options, budget / 4, bounds);
    if (!e) return e.status();
    T0 = std::move(e.value().durations);
    states = std::move(e.value().states);
    estimate_evaluations = e.value().evaluations;
  } else {
    Trajectory traj;
    const int share = budget / 4;
    auto r = share >= 8 ? plan_job(Method::k434, via, {}, without_jerk(start), without_jerk(end),
                                   limits, options, share)
                        : Result<JobPlan>(Error{ErrorCode::kBudgetExhausted, ""});
    if (r) {
      T0 = r.value().durations;
      traj = std::move(r.value().trajectory);
      estimate_evaluations = r.value().evaluations;
    } else {
      T0 = initial_durations(via, limits);
      Interpolator solver;
      if (Status s =
              solver.build(Method::k434, via, T0, without_jerk(start), without_jerk(end), traj);
          !s) {
        return s;
      }
    }
    for (int j = 1; j < W; ++j) states[j] = state_at_knot(traj, bounds[j]);
  }
  if (searches_in_chunks(n, start, end, options)) {
    return plan_in_chunks(method, via, start, end, limits, options, budget - estimate_evaluations,
                          std::move(bounds), std::move(T0), std::move(states),
                          estimate_evaluations);
  }
  return plan_from_estimate(method, via, start, end, limits, options, budget - estimate_evaluations,
                            std::move(bounds), T0, states, estimate_evaluations);
}

}  // namespace gantry::planning
