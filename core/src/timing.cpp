#include "gantry/timing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gantry/polynomial.hpp"

namespace gantry {

namespace {

bool all_zero(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
}

// Below this ratio a constraint is far from active; its r-th root is continued linearly so that
// the infinite slope of the root at zero never reaches the optimiser's linearisation.
constexpr double kLinearBelow = 0.05;

// Continues the r-th root linearly below kLinearBelow; `root` is signed_root(x, r).
double smooth_root(double x, double root, int r) {
  if (r == 1 || x >= kLinearBelow) return root;
  const double h0 = signed_root(kLinearBelow, r);
  const double slope = h0 / (r * kLinearBelow);
  return h0 + slope * (x - kLinearBelow);
}

// Slope of smooth_root with respect to x.
double smooth_root_slope(double x, double root, int r) {
  if (r == 1) return 1.0;
  if (x < kLinearBelow) return signed_root(kLinearBelow, r) / (r * kLinearBelow);
  return root / (r * x);
}

}  // namespace

Status TimingModel::check_gradient_request(bool evaluated, std::span<const double> weights,
                                           std::span<double> gradient) const {
  if (!evaluated) {
    return {ErrorCode::kBadInput, "internal: weighted_gradient() needs a successful evaluate()"};
  }
  if (static_cast<int>(weights.size()) != constraints() ||
      static_cast<int>(gradient.size()) != variables()) {
    return {ErrorCode::kDimensionMismatch, "internal: wrong sizes in weighted_gradient()"};
  }
  return {};
}

Status TimingModel::evaluate_smoothed(std::span<const double>, double, double&, std::span<double>) {
  return {ErrorCode::kBadInput, "internal: this timing model has no fused smoothed evaluation"};
}

double signed_root(double x, int r) {
  if (r == 1) return x;
  if (r == 3) return std::cbrt(x);
  return x >= 0.0 ? std::sqrt(x) : -std::sqrt(-x);
}

Status TimingProblem::setup(Method method, const Eigen::MatrixXd& via_points,
                            std::vector<int> virtual_rows, const BoundaryState& start,
                            const BoundaryState& end, const Limits& limits,
                            std::span<const double> durations) {
  method_ = method;
  via_init_ = via_points;
  virtual_rows_ = std::move(virtual_rows);
  start_ = start;
  end_ = end;
  limits_ = limits;
  segments_ = static_cast<int>(via_points.rows()) - 1;
  axes_ = static_cast<int>(via_points.cols());
  dur_init_.assign(durations.begin(), durations.end());
  if (Status s = validate_interpolation(method, via_points, durations, start, end); !s) return s;
  if (static_cast<int>(limits.axes.size()) != axes_) {
    return {ErrorCode::kDimensionMismatch,
            "limits are given for " + std::to_string(limits.axes.size()) +
                " axes, the via points have " + std::to_string(axes_)};
  }
  scalable_ = all_zero(start.velocity) && all_zero(start.acceleration) && all_zero(start.jerk) &&
              all_zero(end.velocity) && all_zero(end.acceleration) && all_zero(end.jerk);
  double total = 0.0;
  for (double T : durations) total += T;
  t_ref_ = total / segments_;
  // Reference length: the largest extent of the via points over all axes, so that a unit step
  // of a virtual coordinate is a move across the whole job.
  double extent = 0.0;
  for (int a = 0; a < axes_; ++a) {
    extent = std::max(extent, via_points.col(a).maxCoeff() - via_points.col(a).minCoeff());
  }
  l_ref_ = extent > 0.0 ? extent : 1.0;
  via_work_ = via_init_;
  dur_work_ = dur_init_;
  segment_ratio_.assign(segments_, 0.0);
  peak_value_.assign(constraints(), 0.0);
  peak_tau_.assign(constraints(), 0.0);
  evaluated_ = false;
  evaluations_ = 0;
  boundary_variables_ = 0;
  return {};
}

namespace {

int start_orders(Method m) { return can_impose_start_jerk(m) ? 3 : 2; }
int end_orders(Method m) { return can_impose_end_jerk(m) ? 3 : 2; }

std::vector<double>& boundary_vector(BoundaryState& s, int r) {
  return r == 1 ? s.velocity : (r == 2 ? s.acceleration : s.jerk);
}

}  // namespace

void TimingProblem::free_boundary_values() {
  for (int r = 1; r <= 3; ++r) {
    for (BoundaryState* s : {&start_, &end_}) {
      const int orders = s == &start_ ? start_orders(method_) : end_orders(method_);
      std::vector<double>& v = boundary_vector(*s, r);
      if (r <= orders && v.empty()) v.assign(axes_, 0.0);
    }
  }
  boundary_variables_ = (start_orders(method_) + end_orders(method_)) * axes_;
  scalable_ = false;
}

std::vector<double> TimingProblem::initial_variables() const {
  std::vector<double> x(variables(), 0.0);
  for (int k = 0; k < segments_; ++k) x[k] = std::log(dur_init_[k] / t_ref_);
  int i = variables() - boundary_variables_;
  for (const BoundaryState* s : {&start_, &end_}) {
    const int orders = s == &start_ ? start_orders(method_) : end_orders(method_);
    for (int r = 1; r <= orders && boundary_variables_ > 0; ++r) {
      const std::vector<double>& v = r == 1 ? s->velocity : (r == 2 ? s->acceleration : s->jerk);
      for (int a = 0; a < axes_; ++a) x[i++] = v[a];
    }
  }
  return x;
}

// Durations may range over twelve orders of magnitude around the reference: wide enough for
// any sensible optimum, narrow enough to keep the interpolation system well conditioned.
// Boundary values are bounded by the caller (the windowed planner maps its own variables).
double TimingProblem::lower_bound(int i) const {
  if (i >= variables() - boundary_variables_) return -std::numeric_limits<double>::infinity();
  return i < segments_ ? std::log(1e-6) : -4.0;
}
double TimingProblem::upper_bound(int i) const {
  if (i >= variables() - boundary_variables_) return std::numeric_limits<double>::infinity();
  return i < segments_ ? std::log(1e6) : 4.0;
}

void TimingProblem::decode(std::span<const double> x, std::vector<double>& durations,
                           Eigen::MatrixXd& via_points) const {
  durations.resize(segments_);
  for (int k = 0; k < segments_; ++k) durations[k] = t_ref_ * std::exp(x[k]);
  via_points = via_init_;
  int i = segments_;
  for (int row : virtual_rows_) {
    for (int a = 0; a < axes_; ++a) via_points(row, a) += l_ref_ * x[i++];
  }
}

double TimingProblem::total_time(std::span<const double> x) const {
  double total = 0.0;
  for (int k = 0; k < segments_; ++k) total += t_ref_ * std::exp(x[k]);
  return total;
}

Status TimingProblem::evaluate(std::span<const double> x, double* g, double* jacobian) {
  ++evaluations_;
  evaluated_ = false;
  decode(x, dur_work_, via_work_);
  const int boundary_first = variables() - boundary_variables_;
  if (boundary_variables_ > 0) {
    int i = boundary_first;
    for (BoundaryState* s : {&start_, &end_}) {
      const int orders = s == &start_ ? start_orders(method_) : end_orders(method_);
      for (int r = 1; r <= orders; ++r) {
        std::vector<double>& v = boundary_vector(*s, r);
        for (int a = 0; a < axes_; ++a) v[a] = x[i++];
      }
    }
  }
  const Status built = solver_.build(method_, via_work_, dur_work_, start_, end_, traj_);
  const Status sensed =
      built && jacobian != nullptr
          ? solver_.sensitivities(virtual_rows_, d_log_duration_, d_position_,
                                  boundary_variables_ > 0 ? &d_boundary_ : nullptr)
          : Status{};
  if (!built || !sensed) {
    // An optimiser may wander into durations for which the system is singular: mark the point
    // as infeasible as can be, so that callers that go on treat it as a bad step.
    tight_scale_ = std::numeric_limits<double>::infinity();
    std::fill(segment_ratio_.begin(), segment_ratio_.end(), tight_scale_);
    if (g != nullptr) std::fill(g, g + constraints(), 1e3);
    if (jacobian != nullptr) {
      std::fill(jacobian, jacobian + static_cast<std::size_t>(constraints()) * variables(), 0.0);
    }
    return built ? sensed : built;
  }
  for_segment_shares([&](int first, int last) { evaluate_segments(first, last, g, jacobian); });
  // The largest ratio in segment order, as the serial loop took it.
  double worst = -1e300;
  for (int k = 0; k < segments_; ++k) worst = std::max(worst, segment_ratio_[k]);
  tight_scale_ = worst;
  evaluated_ = true;
  return {};
}

template <class Task>
void TimingProblem::for_segment_shares(Task&& task) {
  const int shares = executor_ != nullptr && segments_ >= kParallelFromSegments
                         ? std::max(1, executor_->concurrency())
                         : 1;
  if (shares == 1) {
    task(0, segments_);
    return;
  }
  executor_->parallel_for(shares, [&](int c) {
    const int first = static_cast<int>(static_cast<long long>(segments_) * c / shares);
    const int last = static_cast<int>(static_cast<long long>(segments_) * (c + 1) / shares);
    task(first, last);
  });
}

void TimingProblem::evaluate_segments(int first, int last, double* g, double* jacobian) {
  const int nv = variables();
  const int N = solver_.unknowns();
  const int boundary_first = variables() - boundary_variables_;
  int gi = first * axes_ * 6;
  for (int k = first; k < last; ++k) {
    double seg_worst = -1e300;
    const double inv = 1.0 / dur_work_[k];
    const double inv_pow[4] = {1.0, inv, inv * inv, inv * inv * inv};
    const int off = solver_.offset(k);
    for (int a = 0; a < axes_; ++a) {
      const AxisLimits& L = limits_.axes[a];
      const double lim_max[3] = {L.v_max, L.a_max, L.j_max};
      const double lim_min[3] = {L.v_min, L.a_min, L.j_min};
      // The same exact ranges as segment_range() in extrema.hpp, with the powers of 1 / T
      // computed once per segment (std::pow was a sixth of the evaluation time).
      const double* c = traj_.coefficients(k, a);
      const int deg = traj_.degree(k);
      poly::Range ranges[3];
      poly::derivative_ranges(c, deg, ranges);
      for (int r = 1; r <= 3; ++r) {
        const poly::Range& pr = ranges[r - 1];
        const double lo = pr.min * inv_pow[r];
        const double hi = pr.max * inv_pow[r];
        const double up = hi / lim_max[r - 1];
        const double down = lo / lim_min[r - 1];
        // The roots only where they are used: the larger ratio for the segment's worst (the
        // root is monotone), both for g where it is not continued linearly (r = 1 is free).
        const double larger = std::max(up, down);
        const bool for_g = g != nullptr || jacobian != nullptr;
        const auto needed = [&](double ratio, bool larger_one) {
          return r == 1 || larger_one || (for_g && ratio >= kLinearBelow);
        };
        const double up_root = needed(up, up >= down) ? signed_root(up, r) : 0.0;
        const double down_root = needed(down, down > up) ? signed_root(down, r) : 0.0;
        seg_worst = std::max(seg_worst, larger == up ? up_root : down_root);
        peak_value_[gi] = hi;
        peak_tau_[gi] = pr.max_at;
        peak_value_[gi + 1] = lo;
        peak_tau_[gi + 1] = pr.min_at;
        if (g != nullptr) {
          g[gi] = smooth_root(up, up_root, r) - 1.0;
          g[gi + 1] = smooth_root(down, down_root, r) - 1.0;
        }
        if (jacobian != nullptr) {
          // peak = T_k^-r q(tau*) with q the r-th derivative in tau: at a fixed tau* (the peak
          // moves, but q' = 0 there or tau* is an end) it depends on the coefficients linearly,
          // and on log T_k also through T_k^-r.
          const struct {
            double value, limit, ratio, root, tau;
          } sides[2] = {{hi, lim_max[r - 1], up, up_root, pr.max_at},
                        {lo, lim_min[r - 1], down, down_root, pr.min_at}};
          for (int side = 0; side < 2; ++side) {
            const auto& sd = sides[side];
            double* row = jacobian + static_cast<std::size_t>(gi + side) * nv;
            const double dg_dpeak = smooth_root_slope(sd.ratio, sd.root, r) / sd.limit;
            double w[poly::kCoefficients] = {};
            double tau_power = 1.0;
            for (int i = r; i <= deg; ++i) {
              double ff = 1.0;
              for (int m = 0; m < r; ++m) ff *= static_cast<double>(i - m);
              w[i] = dg_dpeak * inv_pow[r] * ff * tau_power;
              tau_power *= sd.tau;
            }
            for (int m = 0; m < segments_; ++m) {
              const double* dcoef =
                  &d_log_duration_[(static_cast<std::size_t>(m) * axes_ + a) * N + off];
              double d = 0.0;
              for (int i = r; i <= deg; ++i) d += w[i] * dcoef[i];
              if (m == k) d -= dg_dpeak * r * sd.value;
              row[m] = d;
            }
            for (std::size_t v = 0; v < virtual_rows_.size(); ++v) {
              const double* dcoef = &d_position_[v * N + off];
              double d = 0.0;
              for (int i = r; i <= deg; ++i) d += w[i] * dcoef[i];
              for (int b = 0; b < axes_; ++b) {
                row[segments_ + static_cast<int>(v) * axes_ + b] = b == a ? l_ref_ * d : 0.0;
              }
            }
            // A boundary value of axis a moves only axis a, through its own row.
            for (int bv = 0; bv * axes_ < boundary_variables_; ++bv) {
              const double* dcoef = &d_boundary_[static_cast<std::size_t>(bv) * N + off];
              double d = 0.0;
              for (int i = r; i <= deg; ++i) d += w[i] * dcoef[i];
              for (int b = 0; b < axes_; ++b)
                row[boundary_first + bv * axes_ + b] = b == a ? d : 0.0;
            }
          }
        }
        gi += 2;
      }
    }
    segment_ratio_[k] = seg_worst;
  }
}

Status TimingProblem::weighted_gradient(std::span<const double> weights,
                                        std::span<double> gradient) {
  if (Status s = check_gradient_request(evaluated_, weights, gradient); !s) return s;
  return gradient_of_weighted_sum([&](int gi) { return weights[gi]; }, gradient);
}

template <class Weight>
Status TimingProblem::gradient_of_weighted_sum(const Weight& weight, std::span<double> gradient) {
  const int N = solver_.unknowns();
  adjoint_.assign(static_cast<std::size_t>(N) * axes_, 0.0);
  std::fill(gradient.begin(), gradient.end(), 0.0);
  // d phi / d c of phi = sum_i w_i g_i, and the direct part of d phi / d log T_k (the T_k^-r of
  // every peak of segment k), as in the Jacobian of evaluate(): each segment its own.
  for_segment_shares([&](int first, int last) { weigh_segments(first, last, weight, gradient); });
  d_log_duration_.resize(segments_);
  d_position_.resize(virtual_rows_.size() * axes_);
  d_boundary_.resize(boundary_variables_);
  if (Status s = solver_.adjoint_gradient(adjoint_, virtual_rows_, d_log_duration_, d_position_,
                                          d_boundary_);
      !s) {
    return s;
  }
  for (int m = 0; m < segments_; ++m) gradient[m] += d_log_duration_[m];
  for (std::size_t i = 0; i < d_position_.size(); ++i) {
    gradient[segments_ + static_cast<int>(i)] += l_ref_ * d_position_[i];
  }
  const int boundary_first = variables() - boundary_variables_;
  for (int i = 0; i < boundary_variables_; ++i) gradient[boundary_first + i] += d_boundary_[i];
  return {};
}

double TimingProblem::constraint_value(int gi) const {
  // gi = ((k * axes + a) * 3 + r - 1) * 2 + side, as evaluate_segments() counts.
  const int side = gi % 2, r = (gi / 2) % 3 + 1, a = (gi / 6) % axes_;
  const AxisLimits& L = limits_.axes[a];
  const double lim_max[3] = {L.v_max, L.a_max, L.j_max};
  const double lim_min[3] = {L.v_min, L.a_min, L.j_min};
  const double ratio = peak_value_[gi] / (side == 0 ? lim_max[r - 1] : lim_min[r - 1]);
  // smooth_root() needs the root only where it is not continued linearly.
  const double root = r == 1 || ratio >= kLinearBelow ? signed_root(ratio, r) : 0.0;
  return smooth_root(ratio, root, r) - 1.0;
}

Status TimingProblem::evaluate_smoothed(std::span<const double> x, double beta, double& smoothed,
                                        std::span<double> gradient) {
  if (!gradient.empty() && static_cast<int>(gradient.size()) != variables()) {
    return {ErrorCode::kDimensionMismatch, "internal: wrong sizes in evaluate_smoothed()"};
  }
  if (Status s = evaluate(x, nullptr, nullptr); !s) return s;
  const double lambda = tight_scale_;
  if (!std::isfinite(lambda)) return {};
  // The softmax term of constraint gi, 0 below e^-40 of the largest (as the search's own loop
  // over evaluate()'s values); summed in constraint order, so the sum is that loop's.
  const auto term = [&](int gi) {
    const double e = beta * (constraint_value(gi) + 1.0 - lambda);
    return e > -40.0 ? std::exp(e) : 0.0;
  };
  double sum = 0.0;
  for (int gi = 0; gi < constraints(); ++gi) sum += term(gi);
  smoothed = lambda + std::log(sum) / beta;
  if (gradient.empty()) return {};
  // d log S / d x = sum_i softmax_i d g_i / d x / S, the weights taken again term by term.
  const double norm = sum * smoothed;
  return gradient_of_weighted_sum([&](int gi) { return term(gi) / norm; }, gradient);
}

template <class Weight>
void TimingProblem::weigh_segments(int first, int last, const Weight& weight,
                                   std::span<double> gradient) {
  const int N = solver_.unknowns();
  int gi = first * axes_ * 6;
  for (int k = first; k < last; ++k) {
    const double inv = 1.0 / dur_work_[k];
    const double inv_pow[4] = {1.0, inv, inv * inv, inv * inv * inv};
    const int off = solver_.offset(k);
    const int deg = traj_.degree(k);
    for (int a = 0; a < axes_; ++a) {
      const AxisLimits& L = limits_.axes[a];
      const double lim_max[3] = {L.v_max, L.a_max, L.j_max};
      const double lim_min[3] = {L.v_min, L.a_min, L.j_min};
      double* u = &adjoint_[static_cast<std::size_t>(a) * N + off];
      for (int r = 1; r <= 3; ++r) {
        for (int side = 0; side < 2; ++side, ++gi) {
          const double w = weight(gi);
          if (w == 0.0) continue;
          const double limit = side == 0 ? lim_max[r - 1] : lim_min[r - 1];
          const double value = peak_value_[gi];
          const double ratio = value / limit;
          const double dg_dpeak = smooth_root_slope(ratio, signed_root(ratio, r), r) / limit;
          double tau_power = 1.0;
          for (int i = r; i <= deg; ++i) {
            double ff = 1.0;
            for (int m = 0; m < r; ++m) ff *= static_cast<double>(i - m);
            u[i] += w * dg_dpeak * inv_pow[r] * ff * tau_power;
            tau_power *= peak_tau_[gi];
          }
          gradient[k] -= w * dg_dpeak * r * value;
        }
      }
    }
  }
}

}  // namespace gantry
