// The SLSQP phases: refinement of the total time under every peak constraint, and the min-max
// phase that looks for a feasible point when the common scale finds none.

#include <algorithm>
#include <cmath>

#include "optimiser.hpp"

namespace gantry::planning {

namespace {

// Constraints this far from active at the start of a refinement are left out of SLSQP's
// subproblem (see refine()). Measured on the paper's tasks, global and windowed: -0.4 / -0.15
// made the circle's 545 plan 3 % slower, -0.6 / -0.3 and this left every total within 1e-4.
constexpr double kInactiveBelow = -0.8;
// A constraint left out that came this close to active at the refinement's best point gets the
// refinement run again with it.
constexpr double kNearlyActive = -0.4;

}  // namespace

// The objective is analytic; the constraints and their Jacobian cost one evaluation (with the
// exact Jacobian). SLSQP's dense subproblem costs about (constraints) x (variables)^2 per
// iterate, most of a short job's planning time (pick-and-place windowed: 16 variables, 126
// constraints, NLopt's subproblem 55 % of the instructions), while most constraints are far
// from their limit: those with g < kInactiveBelow at the start (a velocity below 20 % of its
// limit, an acceleration below 4 %, a jerk below 0.8 %: mostly the limits on the side a segment
// does not move towards) are left out of the subproblem. Every
// evaluation still computes all of them, so the tight scale, the recorded best point and the
// feasibility of every recorded point stay exact; should a left-out constraint come near its
// limit at the best point, the refinement is run again with it.
std::vector<double> Optimiser::refine(std::vector<double> x, int max_evaluations) {
  const int m = p_.constraints();
  subset_g_.resize(m);
  subset_.clear();
  if (!evaluate(x, subset_g_.data())) return x;
  for (int i = 0; i < m; ++i) {
    if (!prune_inactive_ || subset_g_[i] >= kInactiveBelow) subset_.push_back(i);
  }
  for (int round = 0; round < 2; ++round) {
    x = refine_subset(x, max_evaluations);
    if (!error_.is_ok() || exhausted_ || !best_.found()) break;
    // Any constraint left out that came near its limit at the best point?
    if (!evaluate(best_.x, subset_g_.data())) break;
    const std::size_t before = subset_.size();
    std::vector<char> in(m, 0);
    for (int i : subset_) in[i] = 1;
    for (int i = 0; i < m; ++i) {
      if (in[i] == 0 && subset_g_[i] >= kNearlyActive) subset_.push_back(i);
    }
    if (subset_.size() == before) break;
    std::sort(subset_.begin(), subset_.end());
  }
  return x;
}

std::vector<double> Optimiser::refine_subset(std::vector<double> x, int max_evaluations) {
  const int nv = p_.variables();
  nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(nv));
  std::vector<double> lb(nv), ub(nv);
  for (int i = 0; i < nv; ++i) {
    lb[i] = p_.lower_bound(i);
    ub[i] = p_.upper_bound(i);
    x[i] = std::clamp(x[i], lb[i], ub[i]);
  }
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  time_scale_ = 1.0 / p_.total_time(x);
  opt.set_min_objective(&Optimiser::objective_cb, this);
  opt.add_inequality_mconstraint(&Optimiser::subset_cb, this,
                                 std::vector<double>(subset_.size(), 1e-12));
  // Measured on the docs/tasks jobs: tighter tolerances change the total time by less than
  // 1e-5 relative and cost up to three times the evaluations.
  opt.set_ftol_rel(1e-7);
  opt.set_xtol_rel(1e-6);
  opt.set_maxeval(
      std::max(1, std::min(max_evaluations, budget_ - p_.evaluations()) / per_iterate()));
  opt_handle_ = &opt;
  forget_seen();
  double f = 0.0;
  try {
    if (opt.optimize(x, f) == nlopt::MAXEVAL_REACHED) capped_ = true;
  } catch (const std::exception&) {
    // Roundoff-limited or stopped by the budget: x holds the last point; the best point seen
    // is kept in best_ either way.
  }
  opt_handle_ = nullptr;
  if (!p_.scalable() && !seen_.near_x.empty() && seen_.near_time < p_.total_time(x)) {
    return seen_.near_x;
  }
  return x;
}

// Minimises the largest constraint value t over x (SLSQP on min t subject to g_i(x) <= t),
// stopping as soon as x is feasible with a margin. Finds feasible points where no common scale
// of the initial shape is feasible.
std::vector<double> Optimiser::restore_feasibility(std::vector<double> x, int max_evaluations) {
  const int nv = p_.variables();
  if (!evaluate(x, nullptr)) return x;
  std::vector<double> z = x;
  z.push_back(std::min(p_.tight_scale() - 1.0, 1e3));
  nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(nv + 1));
  std::vector<double> lb(nv + 1), ub(nv + 1);
  for (int i = 0; i < nv; ++i) {
    lb[i] = p_.lower_bound(i);
    ub[i] = p_.upper_bound(i);
    z[i] = std::clamp(z[i], lb[i], ub[i]);
  }
  lb[nv] = -1.0;
  ub[nv] = 2e3;
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(&Optimiser::last_variable_cb, nullptr);
  opt.add_inequality_mconstraint(&Optimiser::minmax_cb, this,
                                 std::vector<double>(p_.constraints(), 1e-12));
  opt.set_ftol_rel(1e-8);
  opt.set_maxeval(
      std::max(1, std::min(max_evaluations, budget_ - p_.evaluations()) / per_iterate()));
  opt_handle_ = &opt;
  forget_seen();
  minmax_stop_ = true;
  double f = 0.0;
  try {
    opt.optimize(z, f);
  } catch (const std::exception&) {
    // Stopped by the budget, by roundoff or because a point is feasible with a margin.
  }
  minmax_stop_ = false;
  opt_handle_ = nullptr;
  // The least violating point evaluated (NLopt's answer is its best point that meets every
  // g_i <= t to 1e-12, often the start): feasible with a margin if the phase succeeded.
  if (!seen_.least_x.empty()) return seen_.least_x;
  z.pop_back();
  return z;
}

// The refinement's constraints: those of subset_, from one evaluation of all.
void Optimiser::subset_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                          void* data) {
  auto* self = static_cast<Optimiser*>(data);
  const unsigned all = static_cast<unsigned>(self->p_.constraints());
  self->subset_g_.resize(all);
  if (grad != nullptr) self->subset_jacobian_.resize(static_cast<std::size_t>(all) * n);
  self->jacobian_.constraints(all, self->subset_g_.data(), n, x,
                              grad != nullptr ? self->subset_jacobian_.data() : nullptr, data);
  for (unsigned i = 0; i < m; ++i) {
    const std::size_t row = static_cast<std::size_t>(self->subset_[i]);
    result[i] = self->subset_g_[row];
    if (grad != nullptr) {
      std::copy_n(&self->subset_jacobian_[row * n], n, grad + static_cast<std::size_t>(i) * n);
    }
  }
}

double Optimiser::last_variable_cb(unsigned n, const double* x, double* grad, void*) {
  if (grad != nullptr) {
    std::fill(grad, grad + n, 0.0);
    grad[n - 1] = 1.0;
  }
  return x[n - 1];
}

// g_i(x) - t for the min-max phase: the constraints of the refinement with one more column.
void Optimiser::minmax_cb(unsigned m, double* result, unsigned n, const double* z, double* grad,
                          void* data) {
  const unsigned nx = n - 1;
  auto* self = static_cast<Optimiser*>(data);
  std::vector<double> gx(grad != nullptr ? static_cast<std::size_t>(m) * nx : 0);
  self->jacobian_.constraints(m, result, nx, z, grad != nullptr ? gx.data() : nullptr, data);
  // Feasible with a margin is all this phase is for (it is recorded as the best plan).
  if (self->minmax_stop_ && self->p_.max_violation() <= -1e-3) self->stop_run();
  const double t = z[nx];
  for (unsigned i = 0; i < m; ++i) result[i] -= t;
  if (grad == nullptr) return;
  for (unsigned i = 0; i < m; ++i) {
    for (unsigned j = 0; j < nx; ++j) grad[i * n + j] = gx[i * nx + j];
    grad[i * n + nx] = -1.0;
  }
}

double Optimiser::objective_cb(unsigned n, const double* x, double* grad, void* data) {
  auto* self = static_cast<Optimiser*>(data);
  const TimingModel& p = self->p_;
  double f = 0.0;
  for (unsigned i = 0; i < n; ++i) {
    const double t = static_cast<int>(i) < p.segments()
                         ? p.reference_time() * std::exp(x[i]) * self->time_scale_
                         : 0.0;
    f += t;
    if (grad != nullptr) grad[i] = t;
  }
  return f;
}

}  // namespace gantry::planning
