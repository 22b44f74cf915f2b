// Phase 2 for long rest-to-rest jobs: L-BFGS on a smooth stand-in for the scaled total time.

#include <algorithm>
#include <cmath>

#include "optimiser.hpp"

namespace gantry::planning {

// Minimises log(sum T) + log(S_beta), where S_beta = (1/beta) log sum_i exp(beta (g_i + 1)) is
// the log-sum-exp of the constraints (an upper bound of the tight scale max(g) + 1 within
// log(m) / beta), for a rising sequence of beta. Its gradient needs one adjoint solve per
// evaluation, O(segments), so the cost per evaluation stays that of one interpolation.
// Every evaluated point is scaled and recorded exactly, as in every other phase.
std::vector<double> Optimiser::smooth_descent(std::vector<double> x, int max_evaluations) {
  const int nv = p_.variables();
  const int stop_at = std::min(budget_, p_.evaluations() + max_evaluations);
  // The fused evaluation needs no per-constraint buffer; the other one holds the constraint
  // values and then, in place, their weights.
  if (!p_.fuses_smoothed_gradient()) smooth_g_.resize(p_.constraints());
  smooth_grad_.resize(nv);
  std::vector<double> lb(nv), ub(nv);
  for (int i = 0; i < nv; ++i) {
    lb[i] = p_.lower_bound(i);
    ub[i] = p_.upper_bound(i);
    x[i] = std::clamp(x[i], lb[i], ub[i]);
  }
  // A first stage this smooth moves many windows of a long job at once; measured on the contour
  // set and on jobs held out of it (docs/planning.md): 50 / 200 / 1000 before left the worst
  // windowed plan at 1.32x of 434 (engraving) where this gives 1.22x, at the same budget.
  const double betas[] = {25.0, 100.0, 500.0};
  for (int stage = 0; stage < 3; ++stage) {
    const int left = stop_at - p_.evaluations();
    if (left <= 1 || exhausted_ || !error_.is_ok()) break;
    nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(nv));
    opt.set_lower_bounds(lb);
    opt.set_upper_bounds(ub);
    beta_ = betas[stage];
    opt.set_min_objective(&Optimiser::smooth_cb, this);
    opt.set_ftol_rel(1e-9);
    opt.set_maxeval(std::max(1, stage == 2 ? left : left / (3 - stage)));
    opt_handle_ = &opt;
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // Stopped by the budget or by roundoff; the best point is recorded either way.
    }
    opt_handle_ = nullptr;
    if (best_.found()) x = best_.x;
  }
  return x;
}

double Optimiser::smooth_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<Optimiser*>(data);
  TimingModel& p = self->p_;
  std::vector<double> xv(x, x + n);
  const auto give_up = [&]() {
    if (grad != nullptr) std::fill(grad, grad + n, 0.0);
    self->stop_run();
    return 1e300;
  };
  const double beta = self->beta_;
  double s = 0.0;
  if (p.fuses_smoothed_gradient()) {
    const std::span<double> g =
        grad != nullptr ? std::span<double>(self->smooth_grad_) : std::span<double>();
    if (!self->evaluate_smoothed(xv, beta, s, g)) return give_up();
    if (!std::isfinite(p.tight_scale()) || !(s > 0.0)) return give_up();
  } else {
    if (!self->evaluate(xv, self->smooth_g_.data())) return give_up();
    const double lambda = p.tight_scale();
    if (!std::isfinite(lambda)) return give_up();
    // log-sum-exp, shifted by the largest term so that nothing overflows
    double sum = 0.0;
    for (std::size_t i = 0; i < self->smooth_g_.size(); ++i) {
      // Terms below e^-40 of the largest change nothing in double precision; leaving them at
      // zero also spares the adjoint their share of the work.
      const double e = beta * (self->smooth_g_[i] + 1.0 - lambda);
      self->smooth_g_[i] = e > -40.0 ? std::exp(e) : 0.0;
      sum += self->smooth_g_[i];
    }
    s = lambda + std::log(sum) / beta;
    if (grad != nullptr) {
      // d log S / d x = sum_i softmax_i d g_i / d x / S
      for (double& w : self->smooth_g_) w /= sum * s;
      if (!p.weighted_gradient(self->smooth_g_, self->smooth_grad_)) return give_up();
    }
  }
  const double total = p.total_time(xv);
  if (grad != nullptr) {
    for (unsigned i = 0; i < n; ++i) {
      grad[i] = self->smooth_grad_[i];
      if (static_cast<int>(i) < p.segments()) {
        grad[i] += p.reference_time() * std::exp(x[i]) / total;
      }
    }
  }
  return std::log(total) + std::log(s);
}

}  // namespace gantry::planning
