// The estimate of a long windowed job from the 434 plans of overlapping chunks: the global 434
// plan it replaces holds one interpolation of the whole job (about 1.45 kB a segment) while it
// searches, and its banded solve runs the whole chain on one thread.

#include "chunked_estimate.hpp"

#include <algorithm>
#include <cmath>

#include "plan_job.hpp"

namespace gantry::planning {

BoundaryState without_jerk(const BoundaryState& s) {
  BoundaryState out = s;
  out.jerk.clear();
  return out;
}

// The state of `traj` at knot i: v and a (continuous there), and the mean of the jerks either
// side (434's jerk jumps at via points; both windows then start from the same value).
BoundaryState state_at_knot(const Trajectory& traj, int i) {
  BoundaryState s;
  const double t = traj.knot(i);
  for (int a = 0; a < traj.axes(); ++a) {
    const AxisState left = traj.state_in(i - 1, a, t), right = traj.state_in(i, a, t);
    s.velocity.push_back(right.v);
    s.acceleration.push_back(right.a);
    s.jerk.push_back(0.5 * (left.j + right.j));
  }
  return s;
}

namespace {

// The distance an axis needs to stop from its velocity limit with its acceleration and jerk
// limits (the slower side of each, so the longer distance): the S-curve's braking distance.
double stopping_distance(const AxisLimits& l) {
  const double v = std::max(l.v_max, -l.v_min);
  const double a = std::min(l.a_max, -l.a_min);
  const double j = std::min(l.j_max, -l.j_min);
  if (v * j >= a * a) return 0.5 * v * (v / a + a / j);  // the acceleration reaches its limit
  return v * std::sqrt(v / j);
}

// The core of chunk c: window bounds [first, last) of `bounds`, `per_chunk` windows each, the
// last chunk taking the rest when it would be less than half a chunk.
std::vector<int> core_bounds(const std::vector<int>& bounds, int per_chunk) {
  const int windows = static_cast<int>(bounds.size()) - 1;
  std::vector<int> cores = {0};
  for (int w = per_chunk; windows - w >= (per_chunk + 1) / 2; w += per_chunk) cores.push_back(w);
  cores.push_back(windows);
  return cores;
}

}  // namespace

double longest_stopping_distance(const Limits& limits) {
  double out = 0.0;
  for (const AxisLimits& l : limits.axes) out = std::max(out, stopping_distance(l));
  return out;
}

bool chunks_estimate(int segments, const PlanOptions& options) {
  const int c = options.estimate_chunk_segments;
  return c > 0 && segments > 2 * c;
}

int chunk_overlap(const Eigen::MatrixXd& via, const Limits& limits, int knot, int direction) {
  const double needed = longest_stopping_distance(limits);
  const int last = static_cast<int>(via.rows()) - 1;
  double covered = 0.0;
  int k = 0;
  for (int i = knot; i + direction >= 0 && i + direction <= last; i += direction) {
    if (k >= kLeastChunkOverlap && covered >= needed) break;
    covered += (via.row(i + direction) - via.row(i)).norm();
    ++k;
  }
  return k;
}

Result<WindowedEstimate> chunked_estimate(const Eigen::MatrixXd& via, const BoundaryState& start,
                                          const BoundaryState& end, const Limits& limits,
                                          const PlanOptions& options, int share,
                                          const std::vector<int>& bounds) {
  const int n = static_cast<int>(via.rows()) - 1;
  const int window_segments = std::max(1, options.window_segments);
  const int per_chunk = std::max(1, options.estimate_chunk_segments / window_segments);
  const std::vector<int> cores = core_bounds(bounds, per_chunk);
  WindowedEstimate out;
  out.durations.assign(static_cast<std::size_t>(n), 0.0);
  out.states.assign(bounds.size(), BoundaryState{});
  double evaluations = 0.0;  // in whole-job interpolations
  for (std::size_t c = 0; c + 1 < cores.size(); ++c) {
    const int core_first = bounds[cores[c]], core_last = bounds[cores[c + 1]];
    const int first = core_first - chunk_overlap(via, limits, core_first, -1);
    const int last = core_last + chunk_overlap(via, limits, core_last, +1);
    const Eigen::MatrixXd piece = via.middleRows(first, last - first + 1);
    const BoundaryState from = first == 0 ? without_jerk(start) : BoundaryState{};
    const BoundaryState to = last == n ? without_jerk(end) : BoundaryState{};
    std::vector<double> T;
    Trajectory traj;
    auto r = share >= 8 ? plan_job(Method::k434, piece, {}, from, to, limits, options, share)
                        : Result<JobPlan>(Error{ErrorCode::kBudgetExhausted, ""});
    if (r) {
      T = std::move(r.value().durations);
      traj = std::move(r.value().trajectory);
      evaluations += static_cast<double>(r.value().evaluations) * (last - first) / n;
    } else {
      // As the global estimate does: the 434 interpolation of the initial shape.
      T = initial_durations(piece, limits);
      Interpolator solver;
      if (Status s = solver.build(Method::k434, piece, T, from, to, traj); !s) return s;
    }
    std::copy(T.begin() + (core_first - first), T.begin() + (core_last - first),
              out.durations.begin() + core_first);
    for (int j = std::max(cores[c], 1); j < cores[c + 1]; ++j) {
      out.states[static_cast<std::size_t>(j)] = state_at_knot(traj, bounds[j] - first);
    }
  }
  out.evaluations = static_cast<int>(std::ceil(evaluations));
  return out;
}

}  // namespace gantry::planning
