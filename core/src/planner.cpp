// Time-optimal timing of the 434 / 445 / 545 / 5455 interpolations (docs/planning.md).
//
// Phases, all counted against PlanOptions::max_evaluations:
//  0. Only with boundary values (no exact time scaling): a feasible starting point, from the
//     rest-to-rest plan's shape with shortened end segments, a scan of the common scale and,
//     failing that, a min-max SLSQP on the largest constraint value.
//  1. Segment equalisation (rest to rest): every segment is shortened by how much slacker its
//     own peaks are than the tightest segment's, accepted only if the scaled time drops. One
//     interpolation per step, affordable for thousands of segments.
//  2. SLSQP (NLopt) on the log-durations and the virtual via point coordinates, minimising the
//     total time subject to every per-segment peak constraint, with the exact Jacobian from
//     the interpolation's sensitivities (one evaluation per iterate); several starts when
//     there are virtual via points. Only for jobs up to max_refined_variables and
//     max_refined_segments, since SLSQP's
//     dense subproblem grows with the cube of the variables; larger rest-to-rest jobs get a
//     bounded L-BFGS search on a smoothed scaled total time instead (gradient by one adjoint
//     solve per evaluation).
// For rest-to-rest jobs every evaluated point is made feasible by the exact time scaling, so
// the best plan so far is always feasible; otherwise only feasible points are recorded.

#include "gantry/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <random>
#include <sstream>
#include <string>

#include "gantry/extrema.hpp"
#include "gantry/timing.hpp"

namespace gantry {

Limits Limits::symmetric(int axes, double v, double a, double j) {
  Limits l;
  l.axes.assign(axes > 0 ? axes : 0, AxisLimits{-v, v, -a, a, -j, j});
  return l;
}

namespace {

std::string fmt(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

const char* quantity_name(int r) {
  return r == 1 ? "velocity" : (r == 2 ? "acceleration" : "jerk");
}
const char* quantity_unit(int r) { return r == 1 ? "mm/s" : (r == 2 ? "mm/s^2" : "mm/s^3"); }
const char* quantity_symbol(int r) { return r == 1 ? "v" : (r == 2 ? "a" : "j"); }

void limits_of(const AxisLimits& l, int r, double& lo, double& hi) {
  lo = r == 1 ? l.v_min : (r == 2 ? l.a_min : l.j_min);
  hi = r == 1 ? l.v_max : (r == 2 ? l.a_max : l.j_max);
}

double value_or_zero(const std::vector<double>& v, int axis) { return v.empty() ? 0.0 : v[axis]; }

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

// Initial durations: per segment, the slowest axis's time for its distance alone under each
// limit taken by itself. Only the shape matters much; the scale is fixed afterwards.
std::vector<double> initial_durations(const Eigen::MatrixXd& via, const Limits& limits) {
  const int n = static_cast<int>(via.rows()) - 1;
  std::vector<double> T(n, 0.0);
  double sum = 0.0;
  int moving = 0;
  for (int k = 0; k < n; ++k) {
    for (int a = 0; a < static_cast<int>(via.cols()); ++a) {
      const AxisLimits& l = limits.axes[a];
      const double d = std::fabs(via(k + 1, a) - via(k, a));
      const double v = std::min(l.v_max, -l.v_min), acc = std::min(l.a_max, -l.a_min),
                   j = std::min(l.j_max, -l.j_min);
      T[k] = std::max({T[k], d / v, 2.0 * std::sqrt(d / acc), 2.0 * std::cbrt(d / j)});
    }
    if (T[k] > 0.0) {
      sum += T[k];
      ++moving;
    }
  }
  // A segment that does not move still needs time to turn around in; give it a share.
  const double fill = moving > 0 ? 0.25 * sum / moving : 1.0;
  for (double& t : T) t = std::max(t, fill);
  return T;
}

// Splits the longest segments of `via` by `count` virtual via points, evenly placed on the
// chord; returns the new rows that are virtual (`base_virtual` are kept and renumbered).
Eigen::MatrixXd insert_virtual_points(const Eigen::MatrixXd& via, int count,
                                      std::vector<int>& virtual_rows) {
  const int n = static_cast<int>(via.rows()) - 1;
  std::vector<int> per(n, 0);
  std::vector<double> chord(n);
  for (int k = 0; k < n; ++k) chord[k] = (via.row(k + 1) - via.row(k)).norm();
  for (int i = 0; i < count; ++i) {
    int best = 0;
    for (int k = 1; k < n; ++k) {
      if (chord[k] / (per[k] + 1) > chord[best] / (per[best] + 1)) best = k;
    }
    ++per[best];
  }
  Eigen::MatrixXd out(via.rows() + count, via.cols());
  virtual_rows.clear();
  int row = 0;
  for (int k = 0; k < n; ++k) {
    out.row(row++) = via.row(k);
    for (int i = 1; i <= per[k]; ++i) {
      const double s = static_cast<double>(i) / (per[k] + 1);
      virtual_rows.push_back(row);
      out.row(row++) = (1.0 - s) * via.row(k) + s * via.row(k + 1);
    }
  }
  out.row(row) = via.row(n);
  return out;
}

// Best plan found so far, as optimisation variables.
struct Best {
  std::vector<double> x;
  double time = std::numeric_limits<double>::infinity();
  bool found() const { return !x.empty(); }
};

// Below this largest constraint value a point counts as feasible for the optimiser: the
// constraints are r-th roots of peak / limit, so it keeps every peak below limit * (1 + 3e-10),
// inside the 1e-9 that check_limits allows.
constexpr double kFeasibleMargin = 1e-10;
// Within this largest constraint value a point is close enough to feasible for the common
// scale to pull it in at a negligible cost in time.
constexpr double kNearFeasible = 1e-6;
// Restarts of the min-max phase when no start was made feasible.
constexpr int kFeasibilityRestarts = 16;

class Optimiser {
 public:
  Optimiser(TimingProblem& p, int budget, bool exact_gradients)
      : p_(p), budget_(budget), exact_gradients_(exact_gradients) {}

  // Evaluations SLSQP spends per iterate.
  int per_iterate() const { return exact_gradients_ ? 1 : p_.variables() + 1; }

  // The whole budget is spent: nothing more can be evaluated.
  bool exhausted() const { return exhausted_; }
  // Some SLSQP run stopped at its share of the budget before converging.
  bool capped() const { return capped_; }
  const Status& error() const { return error_; }
  Best& best() { return best_; }

  bool can_spend(int evals) const { return p_.evaluations() + evals <= budget_; }

  // Evaluates x and records it as a candidate; false if the budget or the solver refused.
  bool evaluate(const std::vector<double>& x, double* g, double* jacobian = nullptr) {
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

  // What an SLSQP run has seen, beyond the feasible best: its iterates sit on the boundary of
  // the feasible set, often a rounding error outside it, and then NLopt hands back its
  // starting point. The least violating point (for the min-max phase) and the fastest point
  // within a hair of feasibility (for refinement without a time scaling, pulled inside by
  // feasible_shift afterwards) are kept here instead.
  struct Seen {
    std::vector<double> least_x;
    double least_violation = std::numeric_limits<double>::infinity();
    std::vector<double> near_x;
    double near_time = std::numeric_limits<double>::infinity();
  };
  void forget_seen() { seen_ = Seen{}; }

  // The least violating point of the whole search.
  const std::vector<double>& least_violating() const { return least_x_; }

  void track(const std::vector<double>& x) {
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
  void record(const std::vector<double>& x) {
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

  // Phase 1 (rest-to-rest jobs only): proposes to shorten every segment by how much slacker
  // its own peaks are than the tightest segment's, and keeps a proposal only if the scaled
  // total time drops (halving the step otherwise), so it can never make the plan worse. It
  // works well for 434, whose cubic inner segments are a stable spline; for the quartic C3
  // inner segments of 445 / 545 / 5455 it rarely finds a descent (see docs/planning.md).
  std::vector<double> equalise(std::vector<double> x, int steps) {
    const int n = p_.segments();
    if (!evaluate(x, nullptr)) return x;
    double f = p_.tight_scale() * p_.total_time(x);
    std::vector<double> dir(n), y;
    double alpha = 0.6;
    for (int it = 0; it < steps && alpha > 1e-2; ++it) {
      const double lambda = p_.tight_scale();
      if (!(lambda > 0.0) || !std::isfinite(f)) break;
      double largest = 0.0;
      for (int k = 0; k < n; ++k) {
        const double rho = p_.segment_ratio(k);
        dir[k] = std::clamp(rho > 0.0 ? std::log(rho / lambda) : -1.0, -1.0, 0.0);
        largest = std::max(largest, -dir[k]);
      }
      if (largest < 1e-6) break;
      for (int k = 0; k < n; ++k) x[k] += std::log(lambda);
      bool accepted = false;
      while (alpha > 1e-2) {
        y = x;
        for (int k = 0; k < n; ++k) {
          y[k] = std::clamp(y[k] + alpha * dir[k], p_.lower_bound(k), p_.upper_bound(k));
        }
        if (!evaluate(y, nullptr)) return x;
        const double fy = p_.tight_scale() * p_.total_time(y);
        if (fy < f) {
          f = fy;
          x = y;
          alpha = std::min(1.0, 1.5 * alpha);
          accepted = true;
          break;
        }
        alpha *= 0.5;
      }
      if (!accepted) break;
    }
    return x;
  }

  // The former phase 2 for long jobs, kept for comparison (PlanOptions::smooth_long_jobs):
  // coordinate descent on the
  // scaled total time, one duration at a time, tightest segments first and lengthened first
  // (they hold the common scale up), slack ones shortened first; a step grows on success and
  // halves on failure. One evaluation per trial, at most `max_evaluations` of them.
  std::vector<double> coordinate_descent(std::vector<double> x, int max_evaluations) {
    const int n = p_.segments();
    const int stop_at = std::min(budget_, p_.evaluations() + max_evaluations);
    if (!evaluate(x, nullptr)) return x;
    double f = p_.tight_scale() * p_.total_time(x);
    std::vector<int> order(n);
    std::vector<double> ratio(n), step(n, 0.5);
    for (int k = 0; k < n; ++k) {
      order[k] = k;
      ratio[k] = p_.segment_ratio(k);
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return ratio[a] > ratio[b]; });
    const double tight = ratio[order.front()];
    std::vector<double> y;
    while (p_.evaluations() < stop_at) {
      bool improved = false;
      for (int k : order) {
        const double first = ratio[k] >= 0.99 * tight ? 1.0 : -1.0;
        bool accepted = false;
        for (double dir : {first, -first}) {
          if (p_.evaluations() >= stop_at) break;
          y = x;
          y[k] = std::clamp(y[k] + dir * step[k], p_.lower_bound(k), p_.upper_bound(k));
          if (!evaluate(y, nullptr)) return x;
          const double fy = p_.tight_scale() * p_.total_time(y);
          if (fy < f) {
            f = fy;
            x = y;
            step[k] = std::min(1.0, 1.5 * step[k]);
            accepted = improved = true;
            break;
          }
        }
        if (!accepted) step[k] *= 0.5;
        if (p_.evaluations() >= stop_at) break;
      }
      if (!improved) break;
    }
    return x;
  }

  // Phase 2 for long rest-to-rest jobs: L-BFGS on a smooth stand-in for the scaled total
  // time, log(sum T) + log(S_beta), where S_beta = (1/beta) log sum_i exp(beta (g_i + 1)) is
  // the log-sum-exp of the constraints (an upper bound of the tight scale max(g) + 1 within
  // log(m) / beta), for a rising sequence of beta. Its gradient needs one adjoint solve per
  // evaluation, O(segments), so the cost per evaluation stays that of one interpolation.
  // Every evaluated point is scaled and recorded exactly, as in every other phase.
  std::vector<double> smooth_descent(std::vector<double> x, int max_evaluations) {
    const int nv = p_.variables();
    const int stop_at = std::min(budget_, p_.evaluations() + max_evaluations);
    smooth_g_.resize(p_.constraints());
    smooth_w_.resize(p_.constraints());
    smooth_grad_.resize(nv);
    std::vector<double> lb(nv), ub(nv);
    for (int i = 0; i < nv; ++i) {
      lb[i] = p_.lower_bound(i);
      ub[i] = p_.upper_bound(i);
      x[i] = std::clamp(x[i], lb[i], ub[i]);
    }
    const double betas[] = {50.0, 200.0, 1000.0};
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

  // Smallest common shift c of the log-durations making x feasible. With non-zero boundary
  // values feasibility is not monotone in c: too short breaks the limits, and so does too long
  // (a boundary acceleration or jerk held over a long segment overshoots), so the search scans
  // both ways from the tight-scale guess, then bisects down to the shortest feasible shift.
  // Returns false when no scanned shift is feasible; x is then the least violating one.
  bool feasible_shift(std::vector<double>& x) {
    const int n = p_.segments();
    auto shifted = [&](double c) {
      std::vector<double> y = x;
      for (int k = 0; k < n; ++k) y[k] = std::clamp(y[k] + c, p_.lower_bound(k), p_.upper_bound(k));
      return y;
    };
    double violation = 0.0;
    auto feasible_at = [&](double c, bool& ok) {
      ok = evaluate(shifted(c), nullptr);
      violation = p_.tight_scale() - 1.0;
      return ok && violation <= kFeasibleMargin;
    };
    if (!evaluate(x, nullptr)) return false;
    // The tight scale is the exact answer for a rest-to-rest job and a fair guess otherwise.
    const double scale0 = p_.tight_scale();
    const double guess = scale0 > 0.0 && std::isfinite(scale0) ? std::log(scale0) : 0.0;
    bool ok = true;
    double found = 0.0, least = std::numeric_limits<double>::infinity(), least_c = guess;
    bool have = false;
    for (int i = 0; i <= 40 && !have; ++i) {
      // guess, +0.25, -0.25, +0.5, -0.5, ... out to +-5 (a factor e^5 either way)
      const double c = guess + (i % 2 == 1 ? 1.0 : -1.0) * 0.25 * ((i + 1) / 2);
      if (feasible_at(c, ok)) {
        found = c;
        have = true;
      } else if (violation < least) {
        least = violation;
        least_c = c;
      }
      if (!ok) return false;
    }
    if (!have) {
      // The feasible window can be narrower than the scan's step (boundary values close to
      // what the limits allow): minimise the violation along c by golden section around the
      // least violating scanned shift.
      const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
      double a = least_c - 0.25, b = least_c + 0.25;
      double c1 = b - gr * (b - a), c2 = a + gr * (b - a);
      double f1 = 0.0, f2 = 0.0;
      if (feasible_at(c1, ok)) have = true, found = c1;
      f1 = violation;
      if (!have && ok && feasible_at(c2, ok)) have = true, found = c2;
      f2 = violation;
      for (int it = 0; it < 30 && !have && ok; ++it) {
        if (f1 < f2) {
          b = c2;
          c2 = c1;
          f2 = f1;
          c1 = b - gr * (b - a);
          if (feasible_at(c1, ok)) have = true, found = c1;
          f1 = violation;
          if (f1 < least) least = f1, least_c = c1;
        } else {
          a = c1;
          c1 = c2;
          f1 = f2;
          c2 = a + gr * (b - a);
          if (feasible_at(c2, ok)) have = true, found = c2;
          f2 = violation;
          if (f2 < least) least = f2, least_c = c2;
        }
      }
      if (!ok) return false;
    }
    if (!have) {
      x = shifted(least_c);
      return false;
    }
    // Walk down while still feasible, then bisect the last step.
    double hi = found, lo = found - 0.25;
    while (feasible_at(lo, ok)) {
      hi = lo;
      lo -= 0.25;
      if (hi < guess - 8.0) break;
    }
    if (!ok) return false;
    while (hi - lo > 1e-9) {
      const double mid = 0.5 * (lo + hi);
      if (feasible_at(mid, ok)) {
        hi = mid;
      } else {
        lo = mid;
      }
      if (!ok) break;
    }
    x = shifted(hi);
    return true;
  }

  // Phase 2: SLSQP from x. The objective is analytic; the constraints and their Jacobian cost
  // one evaluation.
  std::vector<double> refine(std::vector<double> x, int max_evaluations) {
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
    opt.add_inequality_mconstraint(&Optimiser::constraint_cb, this,
                                   std::vector<double>(p_.constraints(), 1e-12));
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

  // Phase 0 for jobs with boundary values: minimises the largest constraint value t over x
  // (SLSQP on min t subject to g_i(x) <= t), stopping as soon as x is feasible with a margin.
  // Finds feasible points where no common scale of the initial shape is feasible.
  std::vector<double> restore_feasibility(std::vector<double> x, int max_evaluations) {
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

 private:
  static double last_variable_cb(unsigned n, const double* x, double* grad, void*) {
    if (grad != nullptr) {
      std::fill(grad, grad + n, 0.0);
      grad[n - 1] = 1.0;
    }
    return x[n - 1];
  }

  // g_i(x) - t for the min-max phase: the constraints of constraint_cb with one more column.
  static void minmax_cb(unsigned m, double* result, unsigned n, const double* z, double* grad,
                        void* data) {
    const unsigned nx = n - 1;
    std::vector<double> gx(grad != nullptr ? static_cast<std::size_t>(m) * nx : 0);
    constraint_cb(m, result, nx, z, grad != nullptr ? gx.data() : nullptr, data);
    auto* self = static_cast<Optimiser*>(data);
    // Feasible with a margin is all this phase is for (it is recorded as the best plan).
    if (self->minmax_stop_ && self->p_.max_violation() <= -1e-3 && self->opt_handle_ != nullptr) {
      self->opt_handle_->force_stop();
    }
    const double t = z[nx];
    for (unsigned i = 0; i < m; ++i) result[i] -= t;
    if (grad == nullptr) return;
    for (unsigned i = 0; i < m; ++i) {
      for (unsigned j = 0; j < nx; ++j) grad[i * n + j] = gx[i * nx + j];
      grad[i * n + nx] = -1.0;
    }
  }

  static double smooth_cb(unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<Optimiser*>(data);
    TimingProblem& p = self->p_;
    std::vector<double> xv(x, x + n);
    const auto give_up = [&]() {
      if (grad != nullptr) std::fill(grad, grad + n, 0.0);
      if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
      return 1e300;
    };
    if (!self->evaluate(xv, self->smooth_g_.data())) return give_up();
    const double lambda = p.tight_scale();
    if (!std::isfinite(lambda)) return give_up();
    // log-sum-exp, shifted by the largest term so that nothing overflows
    const double beta = self->beta_;
    double sum = 0.0;
    for (std::size_t i = 0; i < self->smooth_g_.size(); ++i) {
      // Terms below e^-40 of the largest change nothing in double precision; leaving them at
      // zero also spares the adjoint their share of the work.
      const double e = beta * (self->smooth_g_[i] + 1.0 - lambda);
      self->smooth_w_[i] = e > -40.0 ? std::exp(e) : 0.0;
      sum += self->smooth_w_[i];
    }
    const double s = lambda + std::log(sum) / beta;
    const double total = p.total_time(xv);
    if (grad != nullptr) {
      // d log S / d x = sum_i softmax_i d g_i / d x / S
      for (double& w : self->smooth_w_) w /= sum * s;
      if (!p.weighted_gradient(self->smooth_w_, self->smooth_grad_)) return give_up();
      for (unsigned i = 0; i < n; ++i) {
        grad[i] = self->smooth_grad_[i];
        if (static_cast<int>(i) < p.segments()) {
          grad[i] += p.reference_time() * std::exp(x[i]) / total;
        }
      }
    }
    return std::log(total) + std::log(s);
  }

  static double objective_cb(unsigned n, const double* x, double* grad, void* data) {
    auto* self = static_cast<Optimiser*>(data);
    const TimingProblem& p = self->p_;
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

  // The constraints and, when SLSQP asks for it, their exact Jacobian (TimingProblem): one
  // evaluation either way.
  static void constraint_cb(unsigned m, double* result, unsigned n, const double* x, double* grad,
                            void* data) {
    auto* self = static_cast<Optimiser*>(data);
    if (grad != nullptr && !self->exact_gradients_) {
      forward_difference_cb(m, result, n, x, grad, self);
      return;
    }
    std::vector<double> xv(x, x + n);
    if (!self->can_spend(1)) {
      self->exhausted_ = true;
      std::fill(result, result + m, 0.0);
      if (grad != nullptr) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
      if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
      return;
    }
    if (!self->evaluate(xv, result, grad)) {
      std::fill(result, result + m, 1.0);
      if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
    }
  }

  // The same by forward differences: one evaluation, plus one per variable.
  static void forward_difference_cb(unsigned m, double* result, unsigned n, const double* x,
                                    double* grad, Optimiser* self) {
    std::vector<double> xv(x, x + n);
    if (!self->can_spend(static_cast<int>(n) + 1)) {
      self->exhausted_ = true;
      std::fill(result, result + m, 0.0);
      std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
      if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
      return;
    }
    if (!self->evaluate(xv, result)) {
      std::fill(result, result + m, 1.0);
      if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
      return;
    }
    std::vector<double> g1(m);
    constexpr double h = 1e-7;
    for (unsigned j = 0; j < n; ++j) {
      const double keep = xv[j];
      const bool backwards = keep + h > self->p_.upper_bound(static_cast<int>(j));
      xv[j] = backwards ? keep - h : keep + h;
      if (!self->evaluate(xv, g1.data())) {
        if (self->opt_handle_ != nullptr) self->opt_handle_->force_stop();
        return;
      }
      for (unsigned i = 0; i < m; ++i) {
        const double d = (g1[i] - result[i]) / h;
        grad[static_cast<std::size_t>(i) * n + j] = backwards ? -d : d;
      }
      xv[j] = keep;
    }
  }

  TimingProblem& p_;
  int budget_;
  bool exact_gradients_ = true;
  bool minmax_stop_ = false;
  double beta_ = 1.0;
  std::vector<double> smooth_g_, smooth_w_, smooth_grad_;
  Seen seen_;
  std::vector<double> least_x_;
  double least_violation_ = std::numeric_limits<double>::infinity();
  Best best_;
  bool exhausted_ = false;
  bool capped_ = false;
  Status error_;
  double time_scale_ = 1.0;
  nlopt::opt* opt_handle_ = nullptr;
};

bool is_rest(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration, &s.jerk}) {
    for (double x : *v) {
      if (x != 0.0) return false;
    }
  }
  return true;
}

// One interpolation job (one cycle) planned to optimality within `budget` evaluations.
struct JobPlan {
  Trajectory trajectory;
  Eigen::MatrixXd via_points;
  std::vector<double> durations;
  int evaluations = 0;
  bool exhausted = false;
};

Result<JobPlan> plan_job(Method method, const Eigen::MatrixXd& via,
                         const std::vector<int>& virtual_rows, const BoundaryState& start,
                         const BoundaryState& end, const Limits& limits, const PlanOptions& options,
                         int budget) {
  // Boundary values break the time scaling; the rest-to-rest plan of the same via points
  // (cheap, always feasible) is then the starting shape: its durations already suit the
  // geometry, and only the segments near the ends have to adapt to the boundary values.
  std::vector<double> T0 = initial_durations(via, limits);
  Eigen::MatrixXd via0 = via;
  int rest_evaluations = 0;
  const bool rest = is_rest(start) && is_rest(end);
  if (!rest && budget >= 8) {
    auto r = plan_job(method, via, virtual_rows, BoundaryState{}, BoundaryState{}, limits, options,
                      budget / 4);
    if (r) {
      T0 = r.value().durations;
      via0 = r.value().via_points;
      rest_evaluations = r.value().evaluations;
    }
  }
  budget -= rest_evaluations;
  TimingProblem problem;
  if (Status s = problem.setup(method, via0, virtual_rows, start, end, limits, T0); !s) return s;
  // One evaluation is kept back for rebuilding the best plan at the end.
  Optimiser opt(problem, budget - 1, options.exact_gradients);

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
  if (problem.scalable()) x = opt.equalise(x, std::clamp(budget / 4, 1, 60));
  if (problem.scalable() && !can_refine && options.max_large_job_evaluations > 0) {
    x = options.smooth_long_jobs ? opt.smooth_descent(x, options.max_large_job_evaluations)
                                 : opt.coordinate_descent(x, options.max_large_job_evaluations);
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

}  // namespace

Status validate_limits(const Limits& limits, int axes) {
  if (static_cast<int>(limits.axes.size()) != axes) {
    return {ErrorCode::kDimensionMismatch, "limits are given for " +
                                               std::to_string(limits.axes.size()) +
                                               " axes, the job has " + std::to_string(axes)};
  }
  for (int a = 0; a < axes; ++a) {
    for (int r = 1; r <= 3; ++r) {
      double lo, hi;
      limits_of(limits.axes[a], r, lo, hi);
      if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < 0.0) || !(hi > 0.0)) {
        return {ErrorCode::kBadLimits, std::string(quantity_name(r)) + " limits of axis " +
                                           axis_name(a) + " are [" + fmt(lo) + ", " + fmt(hi) +
                                           "] " + quantity_unit(r) +
                                           "; they must be finite with min < 0 < max"};
      }
    }
  }
  return {};
}

Status check_limits(const Trajectory& traj, const Limits& limits, double relative_tolerance) {
  if (static_cast<int>(limits.axes.size()) != traj.axes()) {
    return {ErrorCode::kDimensionMismatch,
            "limits are given for " + std::to_string(limits.axes.size()) +
                " axes, the trajectory has " + std::to_string(traj.axes())};
  }
  const auto ex = extrema(traj);
  const double f = 1.0 + relative_tolerance;
  for (int a = 0; a < traj.axes(); ++a) {
    const ValueRange* ranges[3] = {&ex[a].velocity, &ex[a].acceleration, &ex[a].jerk};
    for (int r = 1; r <= 3; ++r) {
      double lo, hi;
      limits_of(limits.axes[a], r, lo, hi);
      const ValueRange& vr = *ranges[r - 1];
      const bool over = vr.max > hi * f, under = vr.min < lo * f;
      if (over || under) {
        return {ErrorCode::kInfeasible,
                "axis " + axis_name(a) + " " + quantity_name(r) + " peaks at " +
                    fmt(over ? vr.max : vr.min) + " " + quantity_unit(r) +
                    " at t = " + fmt(over ? vr.max_time : vr.min_time) + " s, beyond its limit " +
                    quantity_symbol(r) + (over ? "_max = " : "_min = ") + fmt(over ? hi : lo) +
                    " " + quantity_unit(r)};
      }
    }
  }
  return {};
}

Result<Plan> plan_by_search(const PlanRequest& request) {
  const int axes = static_cast<int>(request.via_points.cols());
  if (Status s = validate_request(request, axes); !s) return s;
  const Method m = request.method;
  const bool cyclic = request.repetitions > 1;

  // Virtual via points: as many as the method needs, plus those asked for.
  const int points = static_cast<int>(request.via_points.rows());
  const int needed = std::max(0, min_via_points(m) - points);
  const int added = needed + request.options.extra_virtual_points;
  std::vector<int> virtual_rows;
  const Eigen::MatrixXd via = insert_virtual_points(request.via_points, added, virtual_rows);

  // The boundary states of every cycle kind.
  BoundaryState first_start = request.start, last_end = request.end;
  BoundaryState boundary;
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
    boundary.velocity = request.cycle_velocity;
    boundary.acceleration = request.cycle_acceleration;
    boundary.jerk =
        request.cycle_jerk.empty() ? std::vector<double>(axes, 0.0) : request.cycle_jerk;
    if (first_start.jerk.empty()) first_start.jerk.assign(axes, 0.0);
    if (last_end.jerk.empty()) last_end.jerk.assign(axes, 0.0);
  }

  // Shapes and finiteness of the boundary states, and whether the method can impose them.
  {
    const std::vector<double> ones(via.rows() - 1, 1.0);
    if (Status s = validate_interpolation(m, via, ones, first_start, cyclic ? boundary : last_end);
        !s) {
      return s;
    }
    if (cyclic) {
      if (Status s = validate_interpolation(m, via, ones, boundary, last_end); !s) return s;
    }
  }
  // Boundary values the limits exclude.
  {
    const struct {
      const BoundaryState& s;
      const char* name;
      bool at_start;
    } ends[] = {{first_start, "start", true},
                {last_end, "end", false},
                {boundary, "cycle boundary", true},
                {boundary, "cycle boundary", false}};
    for (const auto& e : ends) {
      if (!cyclic && std::string(e.name) == "cycle boundary") continue;
      if (Status s = check_boundary_value(e.s.velocity, request.limits, 1, e.name); !s) return s;
      if (Status s = check_boundary_value(e.s.acceleration, request.limits, 2, e.name); !s)
        return s;
      if (Status s = check_boundary_value(e.s.jerk, request.limits, 3, e.name); !s) return s;
      if (Status s = check_boundary_push(e.s, request.limits, axes, e.at_start, e.name); !s)
        return s;
    }
  }
  {
    bool moves = false;
    for (int i = 1; i < points && !moves; ++i) {
      moves = !(request.via_points.row(i) - request.via_points.row(0)).isZero(0.0);
    }
    auto nonzero = [](const BoundaryState& s) {
      for (const auto* v : {&s.velocity, &s.acceleration, &s.jerk}) {
        for (double x : *v) {
          if (x != 0.0) return true;
        }
      }
      return false;
    };
    if (!moves && !nonzero(first_start) && !nonzero(last_end) && !nonzero(boundary)) {
      return Error{ErrorCode::kBadInput,
                   "all via points coincide and the job starts and ends at rest: there is no "
                   "motion to plan"};
    }
  }

  Plan plan;
  plan.method = m;
  plan.virtual_points = added;
  plan.cycles = request.repetitions;
  const int budget = request.options.max_evaluations;

  if (!cyclic) {
    auto r = plan_job(m, via, virtual_rows, request.start, request.end, request.limits,
                      request.options, budget);
    if (!r) return r.error();
    JobPlan& j = r.value();
    plan.trajectory = std::move(j.trajectory);
    plan.via_points = std::move(j.via_points);
    plan.durations = std::move(j.durations);
    plan.virtual_rows = virtual_rows;
    plan.evaluations = j.evaluations;
    plan.budget_exhausted = j.exhausted;
    plan.cycle_first_segment = {0};
  } else {
    // First, middle and last cycle differ only in their boundary jerk; plan each kind once.
    const int R = request.repetitions;
    const int kinds = R == 2 ? 2 : 3;
    const int share = std::max(1, budget / kinds);
    auto first = plan_job(m, via, virtual_rows, first_start, boundary, request.limits,
                          request.options, share);
    if (!first) return first.error();
    Result<JobPlan> middle = first;
    if (R > 2) {
      middle = plan_job(m, via, virtual_rows, boundary, boundary, request.limits, request.options,
                        share);
      if (!middle) return middle.error();
    }
    auto last = plan_job(m, via, virtual_rows, boundary, last_end, request.limits, request.options,
                         std::max(1, budget - share * (kinds - 1)));
    if (!last) return last.error();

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
    plan.evaluations = first.value().evaluations + last.value().evaluations +
                       (R > 2 ? middle.value().evaluations : 0);
    plan.budget_exhausted =
        first.value().exhausted || last.value().exhausted || (R > 2 && middle.value().exhausted);
    if (Status s =
            check_limits(plan.trajectory, request.limits, request.options.feasibility_tolerance);
        !s) {
      return Error{ErrorCode::kInfeasible,
                   "internal: the cyclic plan fails its final check: " + s.message()};
    }
  }
  plan.metrics = compute_metrics(plan.trajectory);
  return plan;
}

}  // namespace gantry
