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
  windows_.resize(W);
  log_ref_.assign(W, 0.0);
  for (int w = 0; w < W; ++w) {
    const int b0 = bounds_[w], len = bounds_[w + 1] - b0;
    const Method m = window_method(w);
    if (len + 1 < min_via_points(m)) {
      return {ErrorCode::kTooFewViaPoints, "internal: window " + std::to_string(w) + " has " +
                                               std::to_string(len) + " segments"};
    }
    BoundaryState ws = w == 0 ? start : junctions[w];
    BoundaryState we = w + 1 == W ? end : junctions[w + 1];
    if (m == Method::k545) we.jerk.clear();
    Window& win = windows_[w];
    if (Status s = win.problem.setup(m, via_points.middleRows(b0, len + 1), {}, ws, we, limits,
                                     durations.subspan(b0, len));
        !s) {
      return s;
    }
    win.problem.free_boundary_values();
    log_ref_[w] = std::log(t_ref_ / win.problem.reference_time());
    win.x.resize(win.problem.variables());
    win.g.resize(win.problem.constraints());
  }
  evaluations_ = 0;
  evaluated_ = false;
  tight_scale_ = 1.0;
  return {};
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

double WindowedProblem::junction_state(std::span<const double> x, int j, int r, int a) const {
  return x[state_index(j, r, a)] * state_factor(x, j, r, a);
}

// d (window w's local variables) / d x, applied to one row of derivatives by the local
// variables: a log-duration is the global one shifted; a junction value is u * factor, with
// d / d u = factor and d / d x on either side of the junction = -r / 2 * value.
void WindowedProblem::add_chain(std::span<const double> x, int w, const double* local,
                                double* out) const {
  const int b0 = bounds_[w], len = bounds_[w + 1] - b0, W = windows();
  const Method m = window_method(w);
  for (int k = 0; k < len; ++k) out[b0 + k] += local[k];
  int li = len;
  for (int side = 0; side < 2; ++side) {
    const int j = w + side;
    const int orders = side == 0 ? start_orders(m) : end_orders(m);
    const bool inner = j > 0 && j < W;
    for (int r = 1; r <= orders; ++r) {
      for (int a = 0; a < axes_; ++a, ++li) {
        if (!inner || local[li] == 0.0) continue;
        const std::size_t u = state_index(j, r, a);
        const double factor = state_factor(x, j, r, a);
        out[u] += local[li] * factor;
        const double d = local[li] * 0.5 * r * x[u] * factor;
        out[bounds_[j] - 1] -= d;
        out[bounds_[j]] -= d;
      }
    }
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
      local[i++] = w == 0 ? given(start_, r, a) : junction_state(x, w, r, a);
    }
  }
  for (int r = 1; r <= end_orders(m); ++r) {
    for (int a = 0; a < axes_; ++a) {
      local[i++] = w + 1 == windows() ? given(end_, r, a) : junction_state(x, w + 1, r, a);
    }
  }
}

Status WindowedProblem::evaluate(std::span<const double> x, double* g, double* jacobian) {
  ++evaluations_;
  evaluated_ = false;
  const int W = windows();
  const int per_segment = axes_ * 6;
  auto run = [&](int w) {
    Window& win = windows_[w];
    local_variables(x, w, win.x);
    double* gw =
        g != nullptr ? g + static_cast<std::size_t>(bounds_[w]) * per_segment : win.g.data();
    if (jacobian != nullptr) {
      win.jacobian.resize(static_cast<std::size_t>(win.problem.constraints()) *
                          win.problem.variables());
    }
    win.status =
        win.problem.evaluate(win.x, gw, jacobian != nullptr ? win.jacobian.data() : nullptr);
  };
  if (executor_ != nullptr && executor_->concurrency() > 1 && segments_ >= kParallelFromSegments) {
    executor_->parallel_for(W, run);
  } else {
    for (int w = 0; w < W; ++w) run(w);
  }
  double worst = -std::numeric_limits<double>::infinity();
  for (int w = 0; w < W; ++w) {
    if (!windows_[w].status) {
      // A window the trial point makes unsolvable (a singular system, a state that overflowed)
      // is that point's problem, not the job's: as infeasible as can be.
      tight_scale_ = std::numeric_limits<double>::infinity();
      if (g != nullptr) std::fill(g, g + constraints(), 1e3);
      if (jacobian != nullptr) {
        std::fill(jacobian, jacobian + static_cast<std::size_t>(constraints()) * variables(), 0.0);
      }
      return {ErrorCode::kSingularSystem,
              "window " + std::to_string(w + 1) + ": " + windows_[w].status.message()};
    }
    worst = std::max(worst, windows_[w].problem.tight_scale());
  }
  tight_scale_ = worst;
  last_x_.assign(x.begin(), x.end());
  if (jacobian != nullptr) {
    const int nv = variables();
    std::fill(jacobian, jacobian + static_cast<std::size_t>(constraints()) * nv, 0.0);
    for (int w = 0; w < W; ++w) {
      const Window& win = windows_[w];
      const int rows = win.problem.constraints(), cols = win.problem.variables();
      const std::size_t row0 = static_cast<std::size_t>(bounds_[w]) * per_segment;
      for (int i = 0; i < rows; ++i) {
        add_chain(x, w, &win.jacobian[static_cast<std::size_t>(i) * cols],
                  jacobian + (row0 + i) * nv);
      }
    }
  }
  evaluated_ = true;
  return {};
}

Status WindowedProblem::weighted_gradient(std::span<const double> weights,
                                          std::span<double> gradient) {
  if (Status s = check_gradient_request(evaluated_, weights, gradient); !s) return s;
  const int W = windows();
  const int per_segment = axes_ * 6;
  auto run = [&](int w) {
    Window& win = windows_[w];
    win.gradient.assign(win.problem.variables(), 0.0);
    win.status = win.problem.weighted_gradient(
        weights.subspan(static_cast<std::size_t>(bounds_[w]) * per_segment,
                        win.problem.constraints()),
        win.gradient);
  };
  if (executor_ != nullptr && executor_->concurrency() > 1 && segments_ >= kParallelFromSegments) {
    executor_->parallel_for(W, run);
  } else {
    for (int w = 0; w < W; ++w) run(w);
  }
  for (int w = 0; w < W; ++w) {
    if (!windows_[w].status) return windows_[w].status;
  }
  // The chain rule, window by window in order (the same sums whatever ran where).
  std::fill(gradient.begin(), gradient.end(), 0.0);
  for (int w = 0; w < W; ++w) add_chain(last_x_, w, windows_[w].gradient.data(), gradient.data());
  return {};
}

double WindowedProblem::segment_ratio(int k) const {
  const auto it = std::upper_bound(bounds_.begin(), bounds_.end(), k);
  const int w = static_cast<int>(it - bounds_.begin()) - 1;
  return windows_[w].problem.segment_ratio(k - bounds_[w]);
}

void WindowedProblem::decode(std::span<const double> x, std::vector<double>& durations,
                             std::vector<BoundaryState>& states) const {
  durations.resize(segments_);
  for (int k = 0; k < segments_; ++k) durations[k] = t_ref_ * std::exp(x[k]);
  const int W = windows();
  states.assign(W + 1, BoundaryState{});
  states[0] = start_;
  states[W] = end_;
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
