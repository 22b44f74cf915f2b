// Vibration-aware timing: the least total time whose residual of every given mode is within the
// tolerance (docs/vibration.md). The residual of a mode is a smooth function of the timing (the
// closed form of vibration.hpp), oscillating in it: a uniform slow-down moves it through zeros
// and peaks, so the time-optimal plan is the start and SLSQP trades the timing of the segments
// against each other, from a few starting scales, keeping the fastest plan that meets both the
// limits and the tolerance.

#include "suppress_modes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>

#include "gantry/metrics.hpp"
#include "gantry/timing.hpp"
#include "gantry/vibration.hpp"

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

bool is_at_rest(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration}) {
    for (double x : *v) {
      if (x != 0.0) return false;
    }
  }
  return true;
}

// The problem SLSQP sees: the total time over the timing problem's variables, under the
// limits (exact Jacobian) and one residual constraint per mode and axis (forward differences).
class Retiming {
 public:
  Retiming(TimingProblem& tp, std::span<const VibrationMode> modes, double target, double t0)
      : tp_(tp), modes_(modes), target_(target), t0_(t0) {}

  int residual_constraints() const { return static_cast<int>(r_.size()); }
  const Status& error() const { return error_; }

  // Evaluates everything at x once (NLopt asks for the objective and the constraints at the
  // same point one after the other).
  bool at(const double* x) {
    const int n = tp_.variables();
    if (have_ && std::equal(x, x + n, x_.begin())) return error_.is_ok();
    x_.assign(x, x + n);
    have_ = true;
    g_.resize(tp_.constraints());
    jac_.resize(static_cast<std::size_t>(tp_.constraints()) * n);
    if (Status s = tp_.evaluate(x_, g_.data(), jac_.data()); !s) {
      error_ = s;
      return false;
    }
    r_ = residuals();
    grad_.assign(r_.size() * n, 0.0);
    std::vector<double> xi = x_;
    for (int i = 0; i < n; ++i) {
      const double h = kStep * std::max(1.0, std::abs(x_[i]));
      xi[i] = x_[i] + h;
      if (Status s = tp_.evaluate(xi, nullptr); !s) {
        error_ = s;
        return false;
      }
      const std::vector<double> ri = residuals();
      for (std::size_t j = 0; j < r_.size(); ++j) grad_[j * n + i] = (ri[j] - r_[j]) / h;
      xi[i] = x_[i];
    }
    return true;
  }

  std::vector<double> residuals() const {
    std::vector<double> r;
    for (const ModeResidual& m : mode_residuals(tp_.trajectory(), modes_)) r.push_back(m.residual);
    return r;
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
    std::copy(self->g_.begin(), self->g_.end(), result);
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

  TimingProblem& tp_;
  std::span<const VibrationMode> modes_;
  double target_, t0_;
  std::vector<double> x_, g_, jac_, r_, grad_;
  bool have_ = false;
  Status error_;
};

double largest(const std::vector<ModeResidual>& r) {
  double worst = 0.0;
  for (const ModeResidual& m : r) worst = std::max(worst, m.residual);
  return worst;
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

Result<Plan> suppress_modes(const PlanRequest& request, Plan base) {
  const PlanOptions& o = request.options;
  base.residuals = mode_residuals(base.trajectory, o.suppress_modes);
  if (largest(base.residuals) <= o.residual_tolerance) return base;

  TimingProblem tp;
  if (Status s = tp.setup(request.method, base.via_points, base.virtual_rows, request.start,
                          request.end, request.limits, base.durations);
      !s) {
    return s;
  }
  const int n = tp.variables();
  const double t0 = base.metrics.duration;
  const double target = kTargetFraction * o.residual_tolerance;
  const int budget = std::max(1, o.max_evaluations);

  std::vector<double> best_x;
  double best_total = std::numeric_limits<double>::infinity();
  double closest = largest(base.residuals);  // the least worst residual seen, for the refusal
  double closest_total = t0;

  // Checks x exactly (the limits to the feasibility tolerance, every residual to the
  // tolerance), after the exact time scaling that makes a nearly feasible point tight.
  auto accept = [&](std::vector<double> x) {
    if (!tp.evaluate(x, nullptr)) return;
    if (tp.scalable() && tp.tight_scale() > 1.0) {
      const double shift = std::log(tp.tight_scale());
      for (int k = 0; k < tp.segments(); ++k) x[k] += shift;
      if (!tp.evaluate(x, nullptr)) return;
    }
    if (tp.max_violation() > o.feasibility_tolerance) return;
    const double worst = largest(mode_residuals(tp.trajectory(), o.suppress_modes));
    const double total = tp.total_time(x);
    if (worst < closest) {
      closest = worst;
      closest_total = total;
    }
    if (worst <= o.residual_tolerance && total < best_total) {
      best_total = total;
      best_x = std::move(x);
    }
  };

  for (double scale : kStartScales) {
    if (tp.evaluations() >= budget) break;
    std::vector<double> x = tp.initial_variables();
    for (int k = 0; k < tp.segments(); ++k) x[k] += std::log(scale);
    Retiming problem(tp, o.suppress_modes, target, t0);
    if (!problem.at(x.data())) return problem.error();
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
    opt.set_maxeval(std::max(1, std::min(kIterates, left / (n + 1))));
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // A roundoff-limited or failed run still leaves its last point in x: checked below.
    }
    if (!problem.error().is_ok()) return problem.error();
    accept(x);
  }

  if (best_x.empty()) {
    std::ostringstream os;
    os << "no timing within the limits brings every residual below " << o.residual_tolerance
       << " mm (" << tp.evaluations() << " evaluations): the least reached is " << closest
       << " mm at " << closest_total / t0 << "x the time-optimal plan's time; raise the "
       << "tolerance or the limits, or check the mode's frequency";
    return Error{ErrorCode::kInfeasible, os.str()};
  }
  if (Status s = tp.evaluate(best_x, nullptr); !s) return s;
  if (Status s = check_limits(tp.trajectory(), request.limits, o.feasibility_tolerance); !s) {
    return s;
  }
  Plan plan = std::move(base);
  plan.trajectory = tp.trajectory();
  plan.durations = tp.durations();
  plan.via_points = tp.via_points();
  plan.evaluations += tp.evaluations();
  plan.metrics = compute_metrics(plan.trajectory);
  plan.residuals = mode_residuals(plan.trajectory, o.suppress_modes);
  plan.time_optimal_duration = t0;
  return plan;
}

}  // namespace gantry::planning
