// The bookkeeping all phases share: every evaluated point is a candidate for the best plan.

#include "optimiser.hpp"

#include <cmath>

namespace gantry::planning {

bool Optimiser::evaluate(const std::vector<double>& x, double* g, double* jacobian) {
  if (!can_spend(1)) {
    exhausted_ = true;
    return false;
  }
  if (Status s = p_.evaluate(x, g, jacobian); !s) {
    // A singular system at one trial point is that point's problem, not the job's.
    if (s.code() == ErrorCode::kSingularSystem) return true;
    error_ = s;
    return false;
  }
  record(x);
  track(x);
  return true;
}

bool Optimiser::evaluate_smoothed(const std::vector<double>& x, double beta, double& smoothed,
                                  std::span<double> gradient) {
  if (!can_spend(1)) {
    exhausted_ = true;
    return false;
  }
  if (Status s = p_.evaluate_smoothed(x, beta, smoothed, gradient); !s) {
    if (s.code() == ErrorCode::kSingularSystem) return true;
    error_ = s;
    return false;
  }
  record(x);
  track(x);
  return true;
}

void Optimiser::track(const std::vector<double>& x) {
  const double violation = p_.max_violation();
  if (violation < least_violation_) {
    least_violation_ = violation;
    least_x_ = x;
  }
  if (violation < seen_.least_violation) {
    seen_.least_violation = violation;
    seen_.least_x = x;
  }
  if (violation <= kNearFeasible) {
    const double t = p_.total_time(x);
    if (t < seen_.near_time) {
      seen_.near_time = t;
      seen_.near_x = x;
    }
  }
}

// Scales a rest-to-rest shape to tightness (exact), or keeps a point that is feasible.
void Optimiser::record(const std::vector<double>& x) {
  const double lambda = p_.tight_scale();
  if (p_.scalable()) {
    if (!(lambda > 0.0) || !std::isfinite(lambda)) return;
    const double t = lambda * p_.total_time(x);
    if (t < best_.time) {
      best_.time = t;
      best_.x = x;
      for (int k = 0; k < p_.segments(); ++k) best_.x[k] += std::log(lambda);
    }
  } else if (lambda - 1.0 <= kFeasibleMargin) {
    const double t = p_.total_time(x);
    if (t < best_.time) {
      best_.time = t;
      best_.x = x;
    }
  }
}

// The constraints and, when SLSQP asks for it, their exact Jacobian (TimingProblem): one
// evaluation either way.
void Optimiser::exact_constraints_cb(unsigned m, double* result, unsigned n, const double* x,
                                     double* grad, void* data) {
  auto* self = static_cast<Optimiser*>(data);
  std::vector<double> xv(x, x + n);
  if (!self->can_spend(1)) {
    self->exhausted_ = true;
    std::fill(result, result + m, 0.0);
    if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
    self->stop_run();
    return;
  }
  if (!self->evaluate(xv, result, grad)) {
    std::fill(result, result + m, 1.0);
    self->stop_run();
  }
}

const JacobianSource& exact_jacobian() {
  static const JacobianSource exact{&Optimiser::exact_constraints_cb, [](int) { return 1; }};
  return exact;
}

}  // namespace gantry::planning
