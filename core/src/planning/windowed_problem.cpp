#include "windowed_problem.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "windowed.hpp"

namespace gantry::planning {

namespace {

int start_orders(Method m) { return can_impose_start_jerk(m) ? 3 : 2; }
int end_orders(Method m) { return can_impose_end_jerk(m) ? 3 : 2; }

double given(const BoundaryState& s, int r, int a) {
  const std::vector<double>& v = r == 1 ? s.velocity : (r == 2 ? s.acceleration : s.jerk);
  return v.empty() ? 0.0 : v[a];
}

bool rest(const BoundaryState& s) {
  for (const auto* v : {&s.velocity, &s.acceleration, &s.jerk}) {
    for (double x : *v) {
      if (x != 0.0) return false;
    }
  }
  return true;
}

// Below this many segments the windows are evaluated on the calling thread: handing them to an
// executor costs more than it saves.
constexpr int kParallelFromSegments = 48;

}  // namespace

Method WindowedProblem::window_method(int w) const {
  return planning::window_method(method_, w, windows());
}

double WindowedProblem::state_scale(int r, int a) const {
  const AxisLimits& l = limits_.axes[a];
  if (r == 1) return std::max(l.v_max, -l.v_min);
  if (r == 2) return std::max(l.a_max, -l.a_min);
  return std::max(l.j_max, -l.j_min);
}

Status WindowedProblem::setup(Method method, const Eigen::MatrixXd& via_points,
                              std::vector<int> bounds, const BoundaryState& start,
                              const BoundaryState& end, const Limits& limits,
                              std::span<const double> durations,
                              std::span<const BoundaryState> junctions, Executor* executor) {
  method_ = method;
  bounds_ = std::move(bounds);
  start_ = start;
  end_ = end;
  limits_ = limits;
  executor_ = executor;
  segments_ = static_cast<int>(via_points.rows()) - 1;
  axes_ = static_cast<int>(via_points.cols());
  const int W = windows();
  if (W < 1 || bounds_.front() != 0 || bounds_.back() != segments_ ||
      static_cast<int>(junctions.size()) != W + 1 ||
      static_cast<int>(durations.size()) != segments_) {
    return {ErrorCode::kDimensionMismatch, "internal: inconsistent windows"};
  }
  scalable_ = rest(start) && rest(end);
  follow_start_ = follow_end_ = false;
  durations0_.assign(durations.begin(), durations.end());
  double total = 0.0;
  for (double T : durations) total += T;
  t_ref_ = total / segments_;
  tau0_.assign(W + 1, 1.0);
  u0_.assign(static_cast<std::size_t>(3) * axes_ * (W - 1), 0.0);
  for (int j = 1; j < W; ++j) {
    tau0_[j] = std::sqrt(durations[bounds_[j] - 1] * durations[bounds_[j]]);
    for (int r = 1; r <= 3; ++r) {
      for (int a = 0; a < axes_; ++a) {
        u0_[(static_cast<std::size_t>(j - 1) * 3 + (r - 1)) * axes_ + a] =
            given(junctions[j], r, a) / state_scale(r, a);
      }
    }
  }
  via_ = via_points;
  zero_.velocity.assign(axes_, 0.0);
  zero_.acceleration.assign(axes_, 0.0);
  zero_.jerk.assign(axes_, 0.0);
  const int shares = executor_ != nullptr ? std::max(1, executor_->concurrency()) : 1;
  work_.clear();
  work_.resize(shares);
  log_ref_.assign(W, 0.0);
  local_first_.assign(W + 1, 0);
  for (int w = 0; w < W; ++w) {
    const int len = bounds_[w + 1] - bounds_[w];
    const Method m = window_method(w);
    if (len + 1 < min_via_points(m)) {
      return {ErrorCode::kTooFewViaPoints, "internal: window " + std::to_string(w) + " has " +
                                               std::to_string(len) + " segments"};
    }
    Workspace& ws = work_.front();
    if (Status s = prepare(ws, w); !s) return s;
    log_ref_[w] = std::log(t_ref_ / ws.problem.reference_time());
    local_first_[w + 1] = local_first_[w] + static_cast<std::size_t>(ws.problem.variables());
  }
  local_gradient_.assign(local_first_.back(), 0.0);
  window_scale_.assign(W, 1.0);
  window_sum_.assign(W, 1.0);
  window_status_.assign(W, Status{});
  segment_ratio_.assign(segments_, 0.0);
  evaluations_ = 0;
  evaluated_ = false;
  tight_scale_ = 1.0;
  return {};
}

void WindowedProblem::follow_ends(bool start, bool end) {
  follow_start_ = start;
  follow_end_ = end;
  scalable_ = (start || rest(start_)) && (end || rest(end_));
}

Status WindowedProblem::prepare(Workspace& ws, int w) const {
  const int b0 = bounds_[w], len = bounds_[w + 1] - b0, W = windows();
  const Method m = window_method(w);
  // Only the shape of the boundary values matters here: free_boundary_values() makes them
  // variables, set from x at every evaluation.
  ws.start = w == 0 ? start_ : zero_;
  ws.end = w + 1 == W ? end_ : zero_;
  if (m == Method::k545) ws.end.jerk.clear();
  if (Status s = ws.problem.setup(m, via_.middleRows(b0, len + 1), {}, ws.start, ws.end, limits_,
                                  std::span<const double>(durations0_).subspan(b0, len));
      !s) {
    return s;
  }
  ws.problem.free_boundary_values();
  ws.x.resize(ws.problem.variables());
  ws.g.resize(ws.problem.constraints());
  return {};
}

template <class Task>
void WindowedProblem::for_each_window(Task&& task) {
  const int W = windows();
  const bool parallel =
      executor_ != nullptr && executor_->concurrency() > 1 && segments_ >= kParallelFromSegments;
  const int shares = parallel ? std::min(static_cast<int>(work_.size()), W) : 1;
  // Contiguous shares, each with its own workspace; every window writes only its own results,
  // so which share ran it changes nothing.
  const auto run = [&](int c) {
    Workspace& ws = work_[c];
    const int first = static_cast<int>(static_cast<long long>(W) * c / shares);
    const int last = static_cast<int>(static_cast<long long>(W) * (c + 1) / shares);
    for (int w = first; w < last; ++w) task(ws, w);
  };
  if (shares > 1) {
    executor_->parallel_for(shares, run);
  } else {
    run(0);
  }
}

std::vector<double> WindowedProblem::initial_variables() const {
  std::vector<double> x(variables(), 0.0);
  for (int k = 0; k < segments_; ++k) x[k] = std::log(durations0_[k] / t_ref_);
  std::copy(u0_.begin(), u0_.end(), x.begin() + segments_);
  return x;
}

double WindowedProblem::lower_bound(int i) const { return i < segments_ ? std::log(1e-6) : -8.0; }
double WindowedProblem::upper_bound(int i) const { return i < segments_ ? std::log(1e6) : 8.0; }

double WindowedProblem::total_time(std::span<const double> x) const {
  double total = 0.0;
  for (int k = 0; k < segments_; ++k) total += t_ref_ * std::exp(x[k]);
  return total;
}

std::size_t WindowedProblem::state_index(int j, int r, int a) const {
  return static_cast<std::size_t>(segments_) +
         (static_cast<std::size_t>(j - 1) * 3 + (r - 1)) * axes_ + a;
}

double WindowedProblem::state_factor(std::span<const double> x, int j, int r, int a) const {
  const double tau = t_ref_ * std::exp(0.5 * (x[bounds_[j] - 1] + x[bounds_[j]]));
  const double ratio = tau0_[j] / tau;
  double f = ratio;
  for (int i = 1; i < r; ++i) f *= ratio;
  return state_scale(r, a) * f;
}

double WindowedProblem::end_factor(std::span<const double> x, int side, int r) const {
  if (!(side == 0 ? follow_start_ : follow_end_)) return 1.0;
  // 1 / G^r, G the geometric mean of T / T0 over the whole problem (not the end segment
  // alone: the chunks' views of a seam then differ by one pace per chunk, see plan_in_chunks).
  double sum = 0.0;
  for (int k = 0; k < segments_; ++k) sum += std::log(t_ref_ * std::exp(x[k]) / durations0_[k]);
  return std::exp(-r * sum / segments_);
}

double WindowedProblem::end_state(std::span<const double> x, int side, int r, int a) const {
  return given(side == 0 ? start_ : end_, r, a) * end_factor(x, side, r);
}

double WindowedProblem::junction_state(std::span<const double> x, int j, int r, int a) const {
  return x[state_index(j, r, a)] * state_factor(x, j, r, a);
}

void WindowedProblem::chain_terms(std::span<const double> x, int w,
                                  std::vector<ChainTerm>& terms) const {
  const int len = bounds_[w + 1] - bounds_[w], W = windows();
  const Method m = window_method(w);
  terms.clear();
  int li = len;
  for (int side = 0; side < 2; ++side) {
    const int j = w + side;
    const int orders = side == 0 ? start_orders(m) : end_orders(m);
    const bool inner = j > 0 && j < W;
    for (int r = 1; r <= orders; ++r) {
      for (int a = 0; a < axes_; ++a, ++li) {
        if (inner) {
          const std::size_t u = state_index(j, r, a);
          terms.push_back({li, r, u, bounds_[j], x[u], state_factor(x, j, r, a)});
        } else if (side == 0 ? follow_start_ : follow_end_) {
          terms.push_back({li, r, 0, 0, given(side == 0 ? start_ : end_, r, a),
                           end_factor(x, side, r), side == 0 ? 0 : segments_ - 1});
        }
      }
    }
  }
}

// d (window w's local variables) / d x, applied to one row of derivatives by the local
// variables: a log-duration is the global one shifted; a junction value is u * factor, with
// d / d u = factor and d / d x on either side of the junction = -r / 2 * value; a job's end
// that follows the problem's pace is given * factor, with d / d x_k = -r / segments * value.
void WindowedProblem::add_chain(int w, std::span<const ChainTerm> terms, const double* local,
                                double* out) const {
  const int b0 = bounds_[w], len = bounds_[w + 1] - b0;
  for (int k = 0; k < len; ++k) out[b0 + k] += local[k];
  for (const ChainTerm& t : terms) {
    if (local[t.local] == 0.0) continue;
    if (t.segment >= 0) {
      const double d = local[t.local] * t.order * t.x_u * t.factor / segments_;
      for (int k = 0; k < segments_; ++k) out[k] -= d;
      continue;
    }
    out[t.u] += local[t.local] * t.factor;
    const double d = local[t.local] * 0.5 * t.order * t.x_u * t.factor;
    out[t.junction - 1] -= d;
    out[t.junction] -= d;
  }
}

void WindowedProblem::local_variables(std::span<const double> x, int w,
                                      std::vector<double>& local) const {
  const int b0 = bounds_[w], len = bounds_[w + 1] - b0;
  const Method m = window_method(w);
  for (int k = 0; k < len; ++k) local[k] = x[b0 + k] + log_ref_[w];
  int i = len;
  for (int r = 1; r <= start_orders(m); ++r) {
    for (int a = 0; a < axes_; ++a) {
      local[i++] = w == 0 ? end_state(x, 0, r, a) : junction_state(x, w, r, a);
    }
  }
  for (int r = 1; r <= end_orders(m); ++r) {
    for (int a = 0; a < axes_; ++a) {
      local[i++] = w + 1 == windows() ? end_state(x, 1, r, a) : junction_state(x, w + 1, r, a);
    }
  }
}

// Interpolates window w at x in `ws` and takes its tight scale and segment ratios; g: where its
// constraints go (null: the workspace's own buffer); with `jacobian`, its local Jacobian into
// the workspace.
Status WindowedProblem::evaluate_window(Workspace& ws, int w, std::span<const double> x, double* g,
                                        bool jacobian) {
  Status s = prepare(ws, w);
  if (s) {
    local_variables(x, w, ws.x);
    if (jacobian) {
      ws.jacobian.resize(static_cast<std::size_t>(ws.problem.constraints()) *
                         ws.problem.variables());
    }
    s = ws.problem.evaluate(ws.x, g != nullptr ? g : ws.g.data(),
                            jacobian ? ws.jacobian.data() : nullptr);
  }
  window_scale_[w] = s ? ws.problem.tight_scale() : std::numeric_limits<double>::infinity();
  const int b0 = bounds_[w], len = bounds_[w + 1] - b0;
  for (int k = 0; k < len; ++k) segment_ratio_[b0 + k] = s ? ws.problem.segment_ratio(k) : 1e300;
  window_status_[w] = s;
  return s;
}

Status WindowedProblem::finish_evaluation(std::span<const double> x, double* g, double* jacobian) {
  double worst = -std::numeric_limits<double>::infinity();
  for (int w = 0; w < windows(); ++w) {
    if (!window_status_[w]) {
      // A window the trial point makes unsolvable (a singular system, a state that overflowed)
      // is that point's problem, not the job's: as infeasible as can be.
      tight_scale_ = std::numeric_limits<double>::infinity();
      if (g != nullptr) std::fill(g, g + constraints(), 1e3);
      if (jacobian != nullptr) {
        std::fill(jacobian, jacobian + static_cast<std::size_t>(constraints()) * variables(), 0.0);
      }
      return {ErrorCode::kSingularSystem,
              "window " + std::to_string(w + 1) + ": " + window_status_[w].message()};
    }
    worst = std::max(worst, window_scale_[w]);
  }
  tight_scale_ = worst;
  last_x_.assign(x.begin(), x.end());
  evaluated_ = true;
  return {};
}

Status WindowedProblem::evaluate(std::span<const double> x, double* g, double* jacobian) {
  ++evaluations_;
  evaluated_ = false;
  const int per_segment = axes_ * 6, nv = variables();
  if (jacobian != nullptr) {
    std::fill(jacobian, jacobian + static_cast<std::size_t>(constraints()) * nv, 0.0);
  }
  for_each_window([&](Workspace& ws, int w) {
    const std::size_t row0 = static_cast<std::size_t>(bounds_[w]) * per_segment;
    if (!evaluate_window(ws, w, x, g != nullptr ? g + row0 : nullptr, jacobian != nullptr) ||
        jacobian == nullptr) {
      return;
    }
    // The window's rows of the job's Jacobian are its own: written here, in any share. The
    // chain's factors are the same for every row: taken once.
    const int rows = ws.problem.constraints(), cols = ws.problem.variables();
    chain_terms(x, w, ws.chain);
    for (int i = 0; i < rows; ++i) {
      add_chain(w, ws.chain, &ws.jacobian[static_cast<std::size_t>(i) * cols],
                jacobian + (row0 + i) * nv);
    }
  });
  return finish_evaluation(x, g, jacobian);
}

Status WindowedProblem::evaluate_smoothed(std::span<const double> x, double beta, double& smoothed,
                                          std::span<double> gradient) {
  ++evaluations_;
  evaluated_ = false;
  if (!gradient.empty() && static_cast<int>(gradient.size()) != variables()) {
    return {ErrorCode::kDimensionMismatch, "internal: wrong sizes in evaluate_smoothed()"};
  }
  // sum_i exp(beta (g_i + 1 - lambda)) = sum_w exp(beta (lambda_w - lambda)) sum_w(i), with
  // lambda_w window w's own tight scale: each window's part and the gradient of its weighted
  // sum need only its own constraints, taken while its factorisation is at hand.
  for_each_window([&](Workspace& ws, int w) {
    if (!evaluate_window(ws, w, x, nullptr, false)) return;
    const double lambda_w = window_scale_[w];
    ws.weights.resize(ws.g.size());
    double sum = 0.0;
    for (std::size_t i = 0; i < ws.g.size(); ++i) {
      const double e = beta * (ws.g[i] + 1.0 - lambda_w);
      ws.weights[i] = e > -40.0 ? std::exp(e) : 0.0;
      sum += ws.weights[i];
    }
    window_sum_[w] = sum;
    if (gradient.empty()) return;
    const std::span<double> local(local_gradient_.data() + local_first_[w],
                                  local_first_[w + 1] - local_first_[w]);
    window_status_[w] = ws.problem.weighted_gradient(ws.weights, local);
  });
  if (Status s = finish_evaluation(x, nullptr, nullptr); !s) return s;
  const int W = windows();
  double sum = 0.0;
  for (int w = 0; w < W; ++w) {
    sum += window_sum_[w] * std::exp(beta * (window_scale_[w] - tight_scale_));
  }
  smoothed = tight_scale_ + std::log(sum) / beta;
  if (gradient.empty()) return {};
  // d log S / d x = sum_w exp(beta (lambda_w - lambda)) / (sum S) d (window w's sum) / d x,
  // carried to x window by window in order (the same sums whatever ran where).
  std::fill(gradient.begin(), gradient.end(), 0.0);
  for (int w = 0; w < W; ++w) {
    const double e = beta * (window_scale_[w] - tight_scale_);
    if (e <= -40.0) continue;
    const double factor = std::exp(e) / (sum * smoothed);
    const std::size_t first = local_first_[w], count = local_first_[w + 1] - first;
    chain_.resize(count);
    for (std::size_t i = 0; i < count; ++i) chain_[i] = factor * local_gradient_[first + i];
    chain_terms(x, w, terms_);
    add_chain(w, terms_, chain_.data(), gradient.data());
  }
  return {};
}

Status WindowedProblem::weighted_gradient(std::span<const double> weights,
                                          std::span<double> gradient) {
  if (Status s = check_gradient_request(evaluated_, weights, gradient); !s) return s;
  const int W = windows();
  const int per_segment = axes_ * 6;
  for_each_window([&](Workspace& ws, int w) {
    // The same interpolation as the last evaluate(): the same factors, the same gradient.
    Status s = prepare(ws, w);
    if (s) {
      local_variables(last_x_, w, ws.x);
      s = ws.problem.evaluate(ws.x, nullptr, nullptr);
    }
    if (s) {
      const std::span<double> local(local_gradient_.data() + local_first_[w],
                                    local_first_[w + 1] - local_first_[w]);
      s = ws.problem.weighted_gradient(
          weights.subspan(static_cast<std::size_t>(bounds_[w]) * per_segment,
                          ws.problem.constraints()),
          local);
    }
    window_status_[w] = s;
  });
  for (int w = 0; w < W; ++w) {
    if (!window_status_[w]) return window_status_[w];
  }
  // The chain rule, window by window in order (the same sums whatever ran where).
  std::fill(gradient.begin(), gradient.end(), 0.0);
  for (int w = 0; w < W; ++w) {
    chain_terms(last_x_, w, terms_);
    add_chain(w, terms_, local_gradient_.data() + local_first_[w], gradient.data());
  }
  return {};
}

void WindowedProblem::decode(std::span<const double> x, std::vector<double>& durations,
                             std::vector<BoundaryState>& states) const {
  durations.resize(segments_);
  for (int k = 0; k < segments_; ++k) durations[k] = t_ref_ * std::exp(x[k]);
  const int W = windows();
  states.assign(W + 1, BoundaryState{});
  states[0] = start_;
  states[W] = end_;
  for (int side = 0; side < 2; ++side) {
    BoundaryState& s = states[side == 0 ? 0 : W];
    for (int r = 1; r <= 3; ++r) {
      std::vector<double>& v = r == 1 ? s.velocity : (r == 2 ? s.acceleration : s.jerk);
      for (std::size_t a = 0; a < v.size(); ++a) v[a] *= end_factor(x, side, r);
    }
  }
  for (int j = 1; j < W; ++j) {
    for (int r = 1; r <= 3; ++r) {
      std::vector<double>& v =
          r == 1 ? states[j].velocity : (r == 2 ? states[j].acceleration : states[j].jerk);
      v.resize(axes_);
      for (int a = 0; a < axes_; ++a) v[a] = junction_state(x, j, r, a);
    }
  }
}

}  // namespace gantry::planning
