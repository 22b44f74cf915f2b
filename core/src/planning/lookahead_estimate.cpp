// The look-ahead estimate of a long windowed job: feed rates from the geometry, durations from
// two passes along the path, junction states from a chunked 434 fit at those durations.

#include "lookahead_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "plan_job.hpp"

namespace gantry::planning {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The stretch over which segment speed caps are evened out, in stopping distances.
// Measured on the contour set: 0, 1, 2 and 4 differ little but for the helix and the ellipse.
constexpr double kStretchFactor = 2.0;

// The slower side of every limit: the estimate is a shape, and a symmetric one is simplest.
struct AxisBounds {
  double v, a, j;
};

std::vector<AxisBounds> axis_bounds(const Limits& limits) {
  std::vector<AxisBounds> out;
  for (const AxisLimits& l : limits.axes) {
    out.push_back(
        {std::min(l.v_max, -l.v_min), std::min(l.a_max, -l.a_min), std::min(l.j_max, -l.j_min)});
  }
  return out;
}

// The limits of the path speed along one chord: every axis moves |d_a| of the path.
struct PathBounds {
  double v = kInf, a = kInf, j = kInf;
};

// The motion along a stretch of path under a path acceleration limit and a jerk limit, never
// slowing down: from speed v and acceleration a over `distance`, the acceleration rising at the
// jerk limit to its own limit, the speed capped at `cap`. Returns the time it takes and updates
// v and a to their values at the end. The ramp down of the acceleration before the cap is left
// out: the estimate is a shape, and the windowed search corrects it.
double advance(double& v, double& a, double distance, const PathBounds& b, double cap) {
  if (distance <= 0.0) return 0.0;
  if (v >= cap) {
    v = cap;
    a = 0.0;
    return distance / cap;
  }
  a = std::min(a, b.a);
  const double ramp = std::isfinite(b.j) ? (b.a - a) / b.j : 0.0;
  const double ramp_distance = ramp * (v + ramp * (0.5 * a + ramp * b.j / 6.0));
  double t = 0.0;
  if (distance <= ramp_distance) {
    // v t + a t^2 / 2 + j t^3 / 6 = distance, increasing and convex in t: Newton from the right
    // of the root falls onto it monotonically.
    t = ramp;
    for (int it = 0; it < 60; ++it) {
      const double f = t * (v + t * (0.5 * a + t * b.j / 6.0)) - distance;
      const double df = v + t * (a + 0.5 * t * b.j);
      if (!(df > 0.0)) break;
      const double step = f / df;
      t -= step;
      if (std::fabs(step) <= 1e-14 * t) break;
    }
    v += t * (a + 0.5 * t * b.j);
    a += t * b.j;
  } else {
    const double v1 = v + ramp * (a + 0.5 * ramp * b.j);
    const double rest = distance - ramp_distance;
    const double t2 = 2.0 * rest / (v1 + std::sqrt(v1 * v1 + 2.0 * b.a * rest));
    t = ramp + t2;
    v = v1 + b.a * t2;
    a = b.a;
  }
  if (v > cap) {
    // The cap is reached inside the stretch: at least the time at the cap over all of it.
    t = std::max(t, distance / cap);
    v = cap;
    a = 0.0;
  }
  return t;
}

// Sub-steps of one chord in a pass: the cap and the acceleration limit are taken again
// between them.
constexpr int kSubsteps = 4;

// One pass along the segments in the order of `order` (+1 forward, -1 backward): the speed at
// every via point at most `cap` there, starting at rest, the path acceleration of segment k at
// speed v at most accel(k, v). Writes the speed reached at every via point into `reached` and
// the time of every segment into `time`.
template <class AccelLimit>
void pass(const std::vector<double>& chord, const std::vector<PathBounds>& path,
          const std::vector<double>& cap, int order, AccelLimit&& accel,
          std::vector<double>& reached, std::vector<double>& time) {
  const int n = static_cast<int>(chord.size());
  double v = 0.0, a = 0.0;
  const int first = order > 0 ? 0 : n;
  reached[first] = 0.0;
  for (int s = 0; s < n; ++s) {
    const int k = order > 0 ? s : n - 1 - s;  // the segment
    const int next = order > 0 ? k + 1 : k;   // the via point it ends at
    const double ds = chord[k] / kSubsteps;
    double t = 0.0;
    PathBounds b = path[k];
    // The speed to reach by the chord's end (its own cap, the next via point's), approached
    // as the jerk allows: at speed v the acceleration is at most sqrt(2 j (target - v)), so
    // that it is back at zero when the speed gets there (a plan that hits a cap at full
    // acceleration steps its jerk). A small share of the limit stays, so that a pass never
    // stalls.
    const double target = std::min(path[k].v, cap[next]);
    const double least = 0.05 * path[k].a;
    for (int i = 0; i < kSubsteps; ++i) {
      double most = std::min(path[k].a, accel(k, v));
      if (std::isfinite(path[k].j)) {
        most = std::min(most, std::sqrt(2.0 * path[k].j * std::max(0.0, target - v)));
      }
      b.a = std::max(most, least);
      t += advance(v, a, ds, b, v > 0.0 && target <= v ? v : path[k].v);
    }
    if (v > cap[next]) {
      v = cap[next];
      a = 0.0;
    }
    reached[next] = v;
    time[k] = t;
  }
}

// The speed cap of every segment replaced by the least cap of the segments whose midpoints lie
// within `reach` of its own along the path: a sliding minimum (a deque of candidates), O(n).
void smooth_speed_caps(const std::vector<double>& chord, double reach,
                       std::vector<PathBounds>& path) {
  const int n = static_cast<int>(chord.size());
  std::vector<double> mid(n);
  double s = 0.0;
  for (int k = 0; k < n; ++k) {
    mid[k] = s + 0.5 * chord[k];
    s += chord[k];
  }
  std::vector<double> cap(n);
  std::vector<int> queue(n);  // indices with increasing caps
  int head = 0, tail = 0, next = 0;
  for (int k = 0; k < n; ++k) {
    for (; next < n && mid[next] <= mid[k] + reach; ++next) {
      while (tail > head && path[queue[tail - 1]].v >= path[next].v) --tail;
      queue[tail++] = next;
    }
    while (mid[queue[head]] < mid[k] - reach) ++head;
    cap[k] = path[queue[head]].v;
  }
  for (int k = 0; k < n; ++k) path[k].v = cap[k];
}

}  // namespace

std::vector<double> lookahead_durations(const Eigen::MatrixXd& via, const Limits& limits) {
  const int n = static_cast<int>(via.rows()) - 1;
  const int axes = static_cast<int>(via.cols());
  const std::vector<AxisBounds> lim = axis_bounds(limits);
  std::vector<double> chord(n);
  Eigen::MatrixXd dir = Eigen::MatrixXd::Zero(n, axes);  // unit directions (zero on a rest)
  std::vector<PathBounds> path(n);
  for (int k = 0; k < n; ++k) {
    chord[k] = (via.row(k + 1) - via.row(k)).norm();
    if (chord[k] > 0.0) dir.row(k) = (via.row(k + 1) - via.row(k)) / chord[k];
    for (int a = 0; a < axes; ++a) {
      const double d = std::fabs(dir(k, a));
      if (d == 0.0) continue;
      path[k].v = std::min(path[k].v, lim[a].v / d);
      path[k].a = std::min(path[k].a, lim[a].a / d);
      path[k].j = std::min(path[k].j, lim[a].j / d);
    }
  }
  // A path speed that follows every change of direction (an axis's share of the motion sets
  // the cap) would speed up and slow down along every arc, and that takes the acceleration and
  // jerk the arc itself needs (the 434 plan of a helix keeps its speed even). The cap of every
  // segment is the least of the caps within a stretch of path around it.
  smooth_speed_caps(chord, kStretchFactor * longest_stopping_distance(limits), path);
  // The turn at every via point as a curvature vector: the change of direction over the mean of
  // the two chords. At speed v an axis then needs the acceleration v^2 |c_a|, and the jerk
  // v^3 |dc_a / ds|, the change of curvature between neighbouring via points (an isolated corner
  // and a smooth arc alike). The job's ends are at rest and turn nothing.
  Eigen::MatrixXd curvature = Eigen::MatrixXd::Zero(n + 1, axes);
  for (int i = 1; i < n; ++i) {
    const double mean = 0.5 * (chord[i - 1] + chord[i]);
    if (mean > 0.0) curvature.row(i) = (dir.row(i) - dir.row(i - 1)) / mean;
  }
  std::vector<double> cap(n + 1, 0.0);
  for (int i = 1; i < n; ++i) {
    double c = std::min(path[i - 1].v, path[i].v);
    if (chord[i - 1] == 0.0 || chord[i] == 0.0) c = 0.0;  // a via point repeated: turn at rest
    for (int a = 0; a < axes && c > 0.0; ++a) {
      const double bend = std::fabs(curvature(i, a));
      if (bend > 0.0) c = std::min(c, std::sqrt(lim[a].a / bend));
      // The change of curvature, but no more than the turn's own over its chords: a corner's
      // neighbours, which turn nothing, are not slowed by its jerk.
      double change = 0.0;
      if (chord[i - 1] > 0.0) {
        change = std::max(change, std::fabs(curvature(i, a) - curvature(i - 1, a)) / chord[i - 1]);
      }
      if (chord[i] > 0.0) {
        change = std::max(change, std::fabs(curvature(i + 1, a) - curvature(i, a)) / chord[i]);
      }
      change = std::min(change, bend / (0.5 * (chord[i - 1] + chord[i])));
      if (change > 0.0) c = std::min(c, std::cbrt(lim[a].j / change));
    }
    cap[i] = c;
  }
  // Backward from the end at rest (braking read backwards is accelerating), then forward from the
  // start with the speed at every via point also within what the backward pass reached there.
  // Speeding up or slowing down on a curve changes the turn's own acceleration v^2 c_a at
  // 2 v a c_a: an axis's jerk takes that too (half its limit is left to it here), and its
  // acceleration what the turn leaves (the larger turn of the segment's two ends).
  const auto accel = [&](int k, double v) {
    double out = kInf;
    for (int a = 0; a < axes; ++a) {
      const double bend = std::max(std::fabs(curvature(k, a)), std::fabs(curvature(k + 1, a)));
      if (bend == 0.0) continue;
      const double d = std::fabs(dir(k, a));
      if (d > 0.0) out = std::min(out, std::max(0.0, lim[a].a - v * v * bend) / d);
      if (v > 0.0) out = std::min(out, 0.5 * lim[a].j / (2.0 * v * bend));
    }
    return out;
  };
  std::vector<double> back_speed(n + 1), back_time(n), fore_speed(n + 1), fore_time(n);
  pass(chord, path, cap, -1, accel, back_speed, back_time);
  pass(chord, path, back_speed, +1, accel, fore_speed, fore_time);
  std::vector<double> T(n);
  for (int k = 0; k < n; ++k) T[k] = std::max(back_time[k], fore_time[k]);
  fill_resting_segments(T);
  return T;
}

Result<std::vector<BoundaryState>> chunked_fit_states(
    const Eigen::MatrixXd& via, std::span<const double> durations, const BoundaryState& start,
    const BoundaryState& end, const std::vector<int>& bounds, int chunk_segments, int overlap,
    long long* interpolated) {
  const int n = static_cast<int>(via.rows()) - 1;
  const int windows = static_cast<int>(bounds.size()) - 1;
  std::vector<BoundaryState> states(bounds.size());
  if (interpolated != nullptr) *interpolated = 0;
  Interpolator solver;
  Trajectory traj;
  // Cores of whole windows, about chunk_segments each (at least one window).
  int w = 0;
  while (w < windows) {
    int w_end = w + 1;
    while (w_end < windows && bounds[w_end + 1] - bounds[w] <= chunk_segments) ++w_end;
    const int core_first = bounds[w], core_last = bounds[w_end];
    const int first = std::max(0, core_first - overlap);
    const int last = std::min(n, core_last + overlap);
    const BoundaryState from = first == 0 ? without_jerk(start) : BoundaryState{};
    const BoundaryState to = last == n ? without_jerk(end) : BoundaryState{};
    if (Status s = solver.build(Method::k434, via.middleRows(first, last - first + 1),
                                durations.subspan(first, last - first), from, to, traj);
        !s) {
      return s;
    }
    if (interpolated != nullptr) *interpolated += last - first;
    for (int j = std::max(w, 1); j < w_end; ++j) {
      states[static_cast<std::size_t>(j)] = state_at_knot(traj, bounds[j] - first);
    }
    w = w_end;
  }
  return states;
}

bool lookahead_estimates(int segments, const PlanOptions& options) {
  const int from = options.lookahead_estimate_segments;
  return from > 0 && segments >= from;
}

Result<WindowedEstimate> lookahead_estimate(const Eigen::MatrixXd& via, const BoundaryState& start,
                                            const BoundaryState& end, const Limits& limits,
                                            const std::vector<int>& bounds) {
  const int n = static_cast<int>(via.rows()) - 1;
  WindowedEstimate out;
  out.durations = lookahead_durations(via, limits);
  long long interpolated = 0;
  auto states = chunked_fit_states(via, out.durations, start, end, bounds, kFitChunkSegments,
                                   kFitOverlap, &interpolated);
  if (!states) return states.status();
  out.states = std::move(states.value());
  out.evaluations = static_cast<int>((interpolated + n - 1) / n);
  return out;
}

}  // namespace gantry::planning
