// Vibration-aware timing: the least total time whose residual of every given mode is within the
// tolerance (docs/vibration.md). The residual of a mode is a smooth function of the timing (the
// closed form of vibration.hpp), oscillating in it: a uniform slow-down moves it through zeros
// and peaks, so the time-optimal plan is the start and SLSQP trades the timing of the segments
// against each other, from a few starting scales, keeping the fastest plan that meets both the
// limits and the tolerance. A global plan is retimed as one timing problem; a windowed plan in
// its last windows (the whole job when it is short), the earlier ones kept: the residual of the
// whole motion is the sum of the windows' phasors (vibration.hpp), so the tail's timing can
// cancel what the head leaves.

#include "suppress_modes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>

#include "gantry/metrics.hpp"
#include "gantry/timing.hpp"
#include "gantry/vibration.hpp"
#include "residual_constraints.hpp"
#include "windowed.hpp"
#include "windowed_problem.hpp"

namespace gantry::planning {

namespace {

// SLSQP aims below the tolerance by this factor, so that the exact rescaling of the end (which
// moves the residual a little) still leaves it within the tolerance.
constexpr double kTargetFraction = 0.9;
// Relative step of the forward differences of the residual in the log-durations: the residual
// is smooth and cheap, and its gradient is needed to a few digits only.
constexpr double kStep = 1e-6;
// Iterates of one SLSQP run.
constexpr int kIterates = 150;
// Starting scales of the time-optimal timing: the residual is far from convex in the timing,
// and a slightly slower start often lies in another, better basin.
constexpr double kStartScales[] = {1.0, 1.02, 1.05, 1.1, 1.2};
// Relative margin inside the limits for a retiming without an exact rescaling: SLSQP stops a
// few 1e-6 outside its constraints.
constexpr double kLimitMargin = 1e-5;

bool is_at_rest(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration}) {
    for (double x : *v) {
      if (x != 0.0) return false;
    }
  }
  return true;
}

// The residual constraints' values at a point of the timing model being retimed, and their
// gradient by forward differences (the residual is smooth and cheap).
class ResidualSource {
 public:
  virtual ~ResidualSource() = default;
  virtual int size() const = 0;
  // The model was evaluated at x just before.
  virtual Status values(std::span<const double> x, std::span<double> out) = 0;
  // `at`: values(x). Row j of `gradient` (size() x x.size()) is constraint j's.
  virtual Status gradient(std::span<const double> x, std::span<const double> at,
                          std::span<double> gradient) = 0;
};

using Complex = std::complex<double>;

// One global interpolation (timing.hpp's problem): its trajectory at every point.
class GlobalResidual final : public ResidualSource {
 public:
  GlobalResidual(TimingProblem& tp, const ResidualConstraints& rc)
      : tp_(tp), rc_(rc), z_(rc.probes()) {}
  int size() const override { return rc_.size(); }
  Status values(std::span<const double>, std::span<double> out) override {
    rc_.phasors(tp_.trajectory(), z_);
    rc_.ratios(z_, out);
    return {};
  }
  Status gradient(std::span<const double> x, std::span<const double> at,
                  std::span<double> grad) override {
    const std::size_t n = x.size();
    std::vector<double> xi(x.begin(), x.end()), vi(rc_.size());
    for (std::size_t i = 0; i < n; ++i) {
      const double h = kStep * std::max(1.0, std::abs(x[i]));
      xi[i] = x[i] + h;
      if (Status s = tp_.evaluate(xi, nullptr); !s) return s;
      if (Status s = values(xi, vi); !s) return s;
      for (std::size_t j = 0; j < vi.size(); ++j) grad[j * n + i] = (vi[j] - at[j]) / h;
      xi[i] = x[i];
    }
    return {};
  }

 private:
  TimingProblem& tp_;
  const ResidualConstraints& rc_;
  std::vector<Complex> z_;
};

// The last windows of a windowed plan (a WindowedProblem of their own), after a head whose
// phasors are fixed: every window is rebuilt from the decoded point, and a difference step
// rebuilds only the windows whose durations or boundary states it changed.
class TailResidual final : public ResidualSource {
 public:
  TailResidual(const WindowedProblem& problem, Method method, const Eigen::MatrixXd& via,
               std::vector<Complex> head, const ResidualConstraints& rc)
      : problem_(problem), method_(method), via_(via), head_(std::move(head)), rc_(rc) {}
  int size() const override { return rc_.size(); }

  Status values(std::span<const double> x, std::span<double> out) override {
    problem_.decode(x, durations_, states_);
    const int W = problem_.windows(), P = rc_.probes();
    window_z_.assign(static_cast<std::size_t>(W) * P, Complex{});
    for (int w = 0; w < W; ++w) {
      if (Status s = window_phasors(durations_, states_, w, &window_z_[std::size_t(w) * P]); !s) {
        return s;
      }
    }
    compose(durations_, window_z_, out);
    return {};
  }

  Status gradient(std::span<const double> x, std::span<const double> at,
                  std::span<double> grad) override {
    const std::size_t n = x.size();
    const int W = problem_.windows(), P = rc_.probes();
    const std::vector<int>& b = problem_.bounds();
    std::vector<double> xi(x.begin(), x.end()), vi(rc_.size()), d;
    std::vector<BoundaryState> st;
    std::vector<Complex> z;
    for (std::size_t i = 0; i < n; ++i) {
      const double h = kStep * std::max(1.0, std::abs(x[i]));
      xi[i] = x[i] + h;
      problem_.decode(xi, d, st);
      z = window_z_;
      for (int w = 0; w < W; ++w) {
        bool changed = !same(st[w], states_[w]) || !same(st[w + 1], states_[w + 1]);
        for (int k = b[w]; k < b[w + 1] && !changed; ++k) changed = d[k] != durations_[k];
        if (!changed) continue;
        if (Status s = window_phasors(d, st, w, &z[std::size_t(w) * P]); !s) return s;
      }
      compose(d, z, vi);
      for (std::size_t j = 0; j < vi.size(); ++j) grad[j * n + i] = (vi[j] - at[j]) / h;
      xi[i] = x[i];
    }
    return {};
  }

 private:
  static bool same(const BoundaryState& a, const BoundaryState& b) {
    return a.velocity == b.velocity && a.acceleration == b.acceleration && a.jerk == b.jerk;
  }
  Status window_phasors(const std::vector<double>& d, const std::vector<BoundaryState>& st, int w,
                        Complex* out) {
    if (Status s = build_window(method_, via_, d, problem_.bounds(), st, w, solver_, piece_); !s) {
      return s;
    }
    rc_.phasors(piece_, std::span(out, rc_.probes()));
    return {};
  }
  void compose(const std::vector<double>& d, const std::vector<Complex>& z,
               std::span<double> out) const {
    const int W = problem_.windows(), P = rc_.probes();
    const std::vector<int>& b = problem_.bounds();
    std::vector<Complex> acc = head_;
    for (int w = 0; w < W; ++w) {
      double T = 0.0;
      for (int k = b[w]; k < b[w + 1]; ++k) T += d[k];
      rc_.append(acc, std::span(&z[std::size_t(w) * P], P), T);
    }
    rc_.ratios(acc, out);
  }

  const WindowedProblem& problem_;
  Method method_;
  const Eigen::MatrixXd& via_;
  std::vector<Complex> head_;
  const ResidualConstraints& rc_;
  Interpolator solver_;
  Trajectory piece_;
  std::vector<double> durations_;
  std::vector<BoundaryState> states_;
  std::vector<Complex> window_z_;  // per window, per probe, at the last values()
};

// The problem SLSQP sees: the total time over the timing model's variables, under the limits
// (exact Jacobian) and the residual constraints (forward differences; each a ratio to its bound),
// each aimed at `target` (a fraction of 1).
class Retiming {
 public:
  Retiming(TimingModel& tp, ResidualSource& residuals, double target, double t0, double margin)
      : tp_(tp), source_(residuals), target_(target), t0_(t0), margin_(margin) {}

  int residual_constraints() const { return source_.size(); }
  const Status& error() const { return error_; }

  // Evaluates everything at x once (NLopt asks for the objective and the constraints at the
  // same point one after the other).
  bool at(const double* x) {
    const int n = tp_.variables();
    if (have_ && std::equal(x, x + n, x_.begin())) return ok_;
    x_.assign(x, x + n);
    have_ = true;
    g_.resize(tp_.constraints());
    jac_.resize(static_cast<std::size_t>(tp_.constraints()) * n);
    r_.resize(source_.size());
    grad_.assign(r_.size() * n, 0.0);
    Status s = tp_.evaluate(x_, g_.data(), jac_.data());
    if (s) s = source_.values(x_, r_);
    if (s) s = source_.gradient(x_, r_, grad_);
    // A trial point whose interpolation is singular is that point's problem, not the job's (as
    // in the planner's own phases): it reads as violated and SLSQP's line search shortens the
    // step. Any other error ends the run.
    if (!s && s.code() != ErrorCode::kSingularSystem) error_ = s;
    ok_ = s.is_ok();
    return ok_;
  }

  static double objective(unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<Retiming*>(data);
    const int segments = self->tp_.segments();
    const double t_ref = self->tp_.reference_time();
    double total = 0.0;
    for (int k = 0; k < segments; ++k) {
      const double d = t_ref * std::exp(x[k]);
      total += d;
      if (grad != nullptr) grad[k] = d / self->t0_;
    }
    if (grad != nullptr) std::fill(grad + segments, grad + n, 0.0);
    return total / self->t0_;
  }

  static void limits(unsigned m, double* result, unsigned n, const double* x, double* grad,
                     void* data) {
    auto* self = static_cast<Retiming*>(data);
    if (!self->at(x)) return violated(m, result, n, grad);
    for (unsigned j = 0; j < m; ++j) result[j] = self->g_[j] + self->margin_;
    if (grad != nullptr) std::copy(self->jac_.begin(), self->jac_.end(), grad);
  }

  static void vibration(unsigned m, double* result, unsigned n, const double* x, double* grad,
                        void* data) {
    auto* self = static_cast<Retiming*>(data);
    if (!self->at(x)) return violated(m, result, n, grad);
    for (unsigned j = 0; j < m; ++j) {
      result[j] = self->r_[j] / self->target_ - 1.0;
      if (grad != nullptr) {
        for (unsigned i = 0; i < n; ++i) grad[j * n + i] = self->grad_[j * n + i] / self->target_;
      }
    }
  }

 private:
  // A point the interpolation refused: every constraint violated, so SLSQP steps back (the
  // error itself is kept and returned after the run).
  static void violated(unsigned m, double* result, unsigned n, double* grad) {
    std::fill(result, result + m, 1.0);
    if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
  }

  TimingModel& tp_;
  ResidualSource& source_;
  double target_, t0_, margin_;
  std::vector<double> x_, g_, jac_, r_, grad_;
  bool have_ = false, ok_ = false;
  Status error_;
};

// The fastest point of `tp` SLSQP finds from each starting scale that meets the limits and
// every residual constraint within the tolerance, or the least residual it reached.
struct Retimed {
  std::vector<double> x;  // empty: none met the tolerance
  double closest = 0.0, closest_total = 0.0;
};

Retimed retime(TimingModel& tp, std::span<const double> x0, ResidualSource& source,
               const PlanOptions& o, double t0, double start_residual, double good_enough,
               int iterates, Status& error) {
  const int n = tp.variables();
  const double target = kTargetFraction;
  const int budget = std::max(1, o.max_evaluations);
  Retimed out;
  out.closest = start_residual;
  out.closest_total = t0;
  double best_total = std::numeric_limits<double>::infinity();
  std::vector<double> r(source.size());
  Status failure;

  // Checks x exactly (the limits to the feasibility tolerance, every residual to the
  // tolerance), after the exact time scaling that makes a nearly feasible point tight.
  auto accept = [&](std::vector<double> x) {
    if (!tp.evaluate(x, nullptr)) return;
    if (tp.scalable() && tp.tight_scale() > 1.0) {
      const double shift = std::log(tp.tight_scale());
      for (int k = 0; k < tp.segments(); ++k) x[k] += shift;
      if (!tp.evaluate(x, nullptr)) return;
    }
    if (!tp.scalable()) {
      // A tail from a state that is not at rest: a common slow-down is no exact scaling, but
      // for the few 1e-7 SLSQP leaves above a limit it is close enough (and moves the residual
      // by as little), so the durations are lengthened by a few times that until it holds.
      const std::vector<double> from = x;
      const double v = tp.max_violation();
      if (v > o.feasibility_tolerance && !(v < 1e-4)) return;
      for (int k = 0; k < 12 && tp.max_violation() > o.feasibility_tolerance; ++k) {
        x = from;
        const double shift = std::log1p(v * std::pow(2.0, k));
        for (int s = 0; s < tp.segments(); ++s) x[s] += shift;
        if (!tp.evaluate(x, nullptr)) return;
      }
    }
    if (tp.max_violation() > o.feasibility_tolerance) return;
    if (!source.values(x, r)) return;
    const double worst = r.empty() ? 0.0 : *std::max_element(r.begin(), r.end());
    const double total = tp.total_time(x);
    if (worst < out.closest) {
      out.closest = worst;
      out.closest_total = total;
    }
    if (worst <= 1.0 && total < best_total) {
      best_total = total;
      out.x = std::move(x);
    }
  };

  for (double scale : kStartScales) {
    if (tp.evaluations() >= budget || best_total <= good_enough * t0) break;
    std::vector<double> x(x0.begin(), x0.end());
    for (int k = 0; k < tp.segments(); ++k) x[k] += std::log(scale);
    // A problem that is no exact time scaling (a tail from a state not at rest) cannot be made
    // tight by a rescaling afterwards: SLSQP aims inside the limits by kLimitMargin instead.
    Retiming problem(tp, source, target, t0, tp.scalable() ? 0.0 : kLimitMargin);
    if (!problem.at(x.data())) {
      if (!problem.error().is_ok()) {
        error = problem.error();
        return out;
      }
      continue;  // a singular start: the next scale may not be
    }
    nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
    std::vector<double> lb(n), ub(n);
    for (int i = 0; i < n; ++i) {
      lb[i] = tp.lower_bound(i);
      ub[i] = tp.upper_bound(i);
    }
    opt.set_lower_bounds(lb);
    opt.set_upper_bounds(ub);
    opt.set_min_objective(&Retiming::objective, &problem);
    opt.add_inequality_mconstraint(&Retiming::limits, &problem,
                                   std::vector<double>(tp.constraints(), 1e-12));
    opt.add_inequality_mconstraint(&Retiming::vibration, &problem,
                                   std::vector<double>(problem.residual_constraints(), 1e-9));
    opt.set_ftol_rel(1e-9);
    opt.set_xtol_rel(1e-9);
    const int left = budget - tp.evaluations();
    opt.set_maxeval(std::max(1, std::min(iterates, left / (n + 1))));
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // A roundoff-limited or failed run still leaves its last point in x: checked below.
    }
    if (!problem.error().is_ok()) {
      // SLSQP stepped where the interpolation fails (a singular system on a long job): this
      // start is lost, the others may not be. The error is the answer only if none succeeds.
      if (failure.is_ok()) failure = problem.error();
      continue;
    }
    accept(x);
  }
  if (out.x.empty() && !failure.is_ok()) error = failure;
  return out;
}

}  // namespace

Status check_suppression_request(const PlanRequest& request) {
  const PlanOptions& o = request.options;
  if (o.suppress_modes.empty()) return {};
  if (Status s = validate_modes(o.suppress_modes, static_cast<int>(request.via_points.cols()));
      !s) {
    return s;
  }
  if (!std::isfinite(o.residual_tolerance) || o.residual_tolerance <= 0.0) {
    std::ostringstream os;
    os << "the residual tolerance must be finite and > 0 mm, got " << o.residual_tolerance;
    return Error{ErrorCode::kBadInput, os.str()};
  }
  if (!std::isfinite(o.sensitivity_tolerance) || o.sensitivity_tolerance <= 0.0) {
    std::ostringstream os;
    os << "the sensitivity tolerance must be finite and > 0 mm, got " << o.sensitivity_tolerance;
    return Error{ErrorCode::kBadInput, os.str()};
  }
  if (request.repetitions > 1) {
    return Error{ErrorCode::kBadInput,
                 "mode suppression applies to jobs of one cycle: the residual is what is left "
                 "after the motion ends, and a cyclic job's cycles follow each other without rest"};
  }
  if (!is_at_rest(request.end)) {
    return Error{ErrorCode::kBadInput,
                 "mode suppression needs a job that ends at rest (zero end velocity and "
                 "acceleration): the residual is the ringing after the motion"};
  }
  return {};
}

namespace {

// Variables of the tail a windowed plan is retimed in: within these the SLSQP subproblem stays
// small (a few times the planner's own max_refined_variables).
constexpr int kMostTailVariables = 48;
// The tail's starting scales stop at the first retiming within this of its time-optimal time
// (its SLSQP runs cost more than the global one's: docs/vibration.md measures both).
constexpr double kGoodEnough = 1.01;
// NLopt evaluations of one tail run: a tail that does not start at rest cannot be made feasible
// by a rescaling afterwards, so SLSQP must converge to the limits itself.
constexpr int kTailIterates = 600;

Error refusal(const PlanOptions& o, int evaluations, const Retimed& r, double t0) {
  const bool robust = std::any_of(o.suppress_modes.begin(), o.suppress_modes.end(),
                                  [](const VibrationMode& m) { return m.robust; });
  const bool band = std::any_of(o.suppress_modes.begin(), o.suppress_modes.end(),
                                [](const VibrationMode& m) { return m.band > 0.0; });
  std::ostringstream os;
  os << "no timing within the limits brings every residual below " << o.residual_tolerance << " mm";
  if (robust) os << " and every sensitivity below " << o.sensitivity_tolerance << " mm";
  if (band) os << " and every residual across the band below " << o.sensitivity_tolerance << " mm";
  os << " (" << evaluations << " evaluations): the least reached is " << r.closest
     << " times the tolerance at " << r.closest_total / t0
     << "x the time-optimal plan's time; raise the "
     << "tolerance or the limits, or check the mode's frequency";
  return Error{ErrorCode::kInfeasible, os.str()};
}

// The worst of the residual constraints of a plan's trajectory (laid out or window by window),
// over its bound.
double worst_constraint(const Plan& plan, const ResidualConstraints& rc) {
  std::vector<Complex> acc(rc.probes()), z(rc.probes());
  Interpolator solver;
  Trajectory piece;
  for (int w = 0; w < plan.windows; ++w) {
    const Trajectory* t = &plan.trajectory;
    if (plan.windows > 1 || !plan.laid_out()) {
      if (!build_window(plan, w, solver, piece)) return std::numeric_limits<double>::infinity();
      t = &piece;
    }
    rc.phasors(*t, z);
    rc.append(acc, z, t->duration());
  }
  std::vector<double> v(rc.size());
  rc.ratios(acc, v);
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

Result<Plan> retime_global(const PlanRequest& request, Plan base, const ResidualConstraints& rc,
                           double start_worst) {
  const PlanOptions& o = request.options;
  TimingProblem tp;
  if (Status s = tp.setup(request.method, base.via_points, base.virtual_rows, request.start,
                          request.end, request.limits, base.durations);
      !s) {
    return s;
  }
  const double t0 = base.metrics.duration;
  GlobalResidual source(tp, rc);
  Status error;
  const Retimed r =
      retime(tp, tp.initial_variables(), source, o, t0, start_worst, 0.0, kIterates, error);
  if (!error) return error;
  if (r.x.empty()) return refusal(o, tp.evaluations(), r, t0);
  if (Status s = tp.evaluate(r.x, nullptr); !s) return s;
  if (Status s = check_limits(tp.trajectory(), request.limits, o.feasibility_tolerance); !s) {
    return s;
  }
  Plan plan = std::move(base);
  plan.trajectory = tp.trajectory();
  plan.durations = tp.durations();
  plan.via_points = tp.via_points();
  plan.evaluations += tp.evaluations();
  plan.metrics = compute_metrics(plan.trajectory);
  plan.time_optimal_duration = t0;
  return plan;
}

// The windowed plan retimed in its last windows (as many as kMostTailVariables allow, the whole
// job when it is short): a WindowedProblem of the tail from the state at its first via point,
// the head's phasors fixed.
Result<Plan> retime_windowed(const PlanRequest& request, Plan base, const ResidualConstraints& rc,
                             double start_worst) {
  const PlanOptions& o = request.options;
  const int W = base.windows, axes = static_cast<int>(base.via_points.cols());
  const std::vector<int>& bounds = base.window_first_segment;
  int first = W - 1;  // the tail's first window
  while (first > 0 &&
         (bounds[W] - bounds[first - 1]) + 3 * axes * (W - first) <= kMostTailVariables) {
    --first;
  }
  const int b0 = bounds[first], segments = bounds[W] - b0;
  std::vector<Complex> head(rc.probes()), z(rc.probes());
  {
    Interpolator solver;
    Trajectory piece;
    for (int w = 0; w < first; ++w) {
      if (Status s = build_window(base, w, solver, piece); !s) return s;
      rc.phasors(piece, z);
      rc.append(head, z, piece.duration());
    }
  }
  const Eigen::MatrixXd via = base.via_points.middleRows(b0, segments + 1);
  std::vector<int> tail_bounds;
  for (int w = first; w <= W; ++w) tail_bounds.push_back(bounds[w] - b0);
  const std::vector<BoundaryState> junctions(base.window_states.begin() + first,
                                             base.window_states.end());
  const std::span<const double> tail_durations(base.durations.data() + b0,
                                               static_cast<std::size_t>(segments));
  WindowedProblem tp;
  if (Status s =
          tp.setup(request.method, via, tail_bounds, base.window_states[first],
                   base.window_states[W], request.limits, tail_durations, junctions, o.executor);
      !s) {
    return s;
  }
  double tail_t0 = 0.0;
  for (double d : tail_durations) tail_t0 += d;
  const double t0 = base.metrics.duration;
  TailResidual source(tp, request.method, via, head, rc);
  Status error;
  const Retimed r = retime(tp, tp.initial_variables(), source, o, tail_t0, start_worst, kGoodEnough,
                           kTailIterates, error);
  if (!error) return error;
  if (r.x.empty()) {
    Retimed whole = r;
    whole.closest_total += t0 - tail_t0;
    return refusal(o, tp.evaluations(), whole, t0);
  }
  std::vector<double> durations;
  std::vector<BoundaryState> states;
  tp.decode(r.x, durations, states);
  Plan plan = std::move(base);
  std::copy(durations.begin(), durations.end(), plan.durations.begin() + b0);
  std::copy(states.begin(), states.end(), plan.window_states.begin() + first);
  if (Status s = build_windows(plan.method, plan.via_points, plan.durations,
                               plan.window_first_segment, plan.window_states, request.limits,
                               o.feasibility_tolerance, o.lay_out, plan.trajectory, plan.metrics);
      !s) {
    return s;
  }
  if (plan.laid_out()) plan.metrics = compute_metrics(plan.trajectory);
  plan.evaluations += tp.evaluations();
  plan.time_optimal_duration = t0;
  return plan;
}

// The residual of every mode on every axis of a plan, laid out or not.
std::vector<ModeResidual> plan_residuals(const Plan& plan, std::span<const VibrationMode> modes) {
  if (plan.laid_out()) return mode_residuals(plan.trajectory, modes);
  // Window by window: every mode's residual, its sensitivity (a robust probe for all) and its
  // band's residuals.
  std::vector<VibrationMode> robust(modes.begin(), modes.end());
  for (VibrationMode& m : robust) m.robust = true;
  const int axes = static_cast<int>(plan.via_points.cols());
  const ResidualConstraints rc(robust, axes, 1.0, 1.0);
  std::vector<Complex> acc(rc.probes()), z(rc.probes());
  Interpolator solver;
  Trajectory piece;
  for (int w = 0; w < plan.windows; ++w) {
    if (!build_window(plan, w, solver, piece)) return {};
    rc.phasors(piece, z);
    rc.append(acc, z, piece.duration());
  }
  std::vector<double> v(rc.size());
  rc.values(acc, v);
  std::vector<ModeResidual> out;
  std::size_t c = 0;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    // In ResidualConstraints' order: residual, sensitivity, then the band's residuals.
    const std::size_t band = band_frequencies(modes[m]).size();
    auto add = [&](int a) {
      double worst = 0.0;
      for (std::size_t k = 0; k < band; ++k) worst = std::max(worst, v[c + 2 + k]);
      out.push_back(
          {static_cast<int>(m), a, modes[m].frequency_hz, modes[m].damping, v[c], v[c + 1], worst});
      c += 2 + band;
    };
    if (modes[m].axes.empty()) {
      for (int a = 0; a < axes; ++a) add(a);
    } else {
      for (int a : modes[m].axes) add(a);
    }
  }
  return out;
}

}  // namespace

Result<Plan> suppress_modes(const PlanRequest& request, Plan base) {
  const PlanOptions& o = request.options;
  const ResidualConstraints rc(o.suppress_modes, static_cast<int>(request.via_points.cols()),
                               o.residual_tolerance, o.sensitivity_tolerance);
  const double start_worst = worst_constraint(base, rc);
  if (start_worst <= 1.0) {
    base.residuals = plan_residuals(base, o.suppress_modes);
    return base;
  }
  Result<Plan> plan = base.windows > 1 ? retime_windowed(request, std::move(base), rc, start_worst)
                                       : retime_global(request, std::move(base), rc, start_worst);
  if (plan) plan.value().residuals = plan_residuals(plan.value(), o.suppress_modes);
  return plan;
}

}  // namespace gantry::planning
