#include "gantry/controlled_stop.hpp"

#include <algorithm>
#include <cmath>

namespace gantry {

namespace {

// |peak| / limit of derivative r of one normalised segment of duration h.
double ratio(const poly::Coefficients& c, int r, double h, double lo, double hi) {
  double d[poly::kCoefficients];
  const int deg = poly::derivative(c.data(), poly::kMaxDegree, r, d);
  if (deg < 0) return 0.0;
  const poly::Range range = poly::range_on_unit_interval(d, deg);
  const double scale = 1.0 / std::pow(h, r);
  double q = 0.0;
  if (range.max * scale > 0.0) q = std::max(q, range.max * scale / hi);
  if (range.min * scale < 0.0) q = std::max(q, range.min * scale / lo);
  return q;
}

// Ascending insertion sort of the first m entries. At most kMaxStopAxes knots: std::sort's
// introsort buys nothing here, and GCC's -Warray-bounds misreads its unrolled paths over a
// fixed-size std::array as reaching past the end.
void sort_knots(std::array<double, kMaxStopSegments>& knots, int m) {
  for (int i = 1; i < m; ++i) {
    const double x = knots[i];
    int k = i;
    for (; k > 0 && knots[k - 1] > x; --k) knots[k] = knots[k - 1];
    knots[k] = x;
  }
}

}  // namespace

AxisState ControlledStop::state(int axis, double t) const {
  AxisState s;
  if (segments == 0) {
    s.p = coefficients[0][axis][0];
    return s;
  }
  double start = 0.0;
  int k = 0;
  while (k < segments - 1 && t > start + durations[k]) start += durations[k++];
  const double h = durations[k];
  const poly::Coefficients& c = coefficients[k][axis];
  if (t >= duration_s) {
    s.p = poly::evaluate(c.data(), poly::kMaxDegree, 1.0);  // at rest from then on
    return s;
  }
  const double tau = std::clamp((t - start) / h, 0.0, 1.0);
  double d[poly::kCoefficients];
  double* outs[] = {&s.p, &s.v, &s.a, &s.j, &s.s};
  for (int r = 0; r <= 4; ++r) {
    const int deg = poly::derivative(c.data(), poly::kMaxDegree, r, d);
    *outs[r] = deg < 0 ? 0.0 : poly::evaluate(d, deg, tau) / std::pow(h, r);
  }
  return s;
}

Trajectory ControlledStop::to_trajectory() const {
  Trajectory t;
  const int n = std::max(segments, 1);
  std::array<double, kMaxStopSegments> d{};
  std::array<int, kMaxStopSegments> deg{};
  for (int k = 0; k < n; ++k) {
    d[k] = segments == 0 ? 1e-9 : durations[k];
    deg[k] = 5;
  }
  t.reset(axes, std::span<const double>(d.data(), n), std::span<const int>(deg.data(), n));
  for (int k = 0; k < n; ++k) {
    for (int a = 0; a < axes; ++a) {
      std::copy(coefficients[k][a].begin(), coefficients[k][a].end(), t.coefficients(k, a));
    }
  }
  return t;
}

ControlledStop plan_controlled_stop(std::span<const AxisMotion> start, const Limits& limits,
                                    double relative_tolerance) {
  ControlledStop stop;
  const int n = static_cast<int>(std::min<std::size_t>(start.size(), kMaxStopAxes));
  stop.axes = n;
  if (static_cast<int>(limits.axes.size()) < n) return stop;  // within_limits = false
  for (int i = 0; i < n; ++i) stop.coefficients[0][i][0] = start[i].p;
  if (std::all_of(start.begin(), start.begin() + n,
                  [](const AxisMotion& s) { return s.v == 0.0 && s.a == 0.0; })) {
    stop.within_limits = true;
    return stop;
  }

  // Phase 1: per axis, the time at full jerk (against the acceleration) to take a to zero.
  std::array<double, kMaxStopAxes> t_zero{}, jerk{}, v1{};
  double T1 = 0.0;
  for (int i = 0; i < n; ++i) {
    const AxisLimits& l = limits.axes[i];
    const double a = start[i].a;
    jerk[i] = a > 0.0 ? l.j_min : (a < 0.0 ? l.j_max : 0.0);
    t_zero[i] = a != 0.0 ? -a / jerk[i] : 0.0;
    v1[i] = start[i].v + 0.5 * a * t_zero[i];
    T1 = std::max(T1, t_zero[i]);
  }
  // Phase 2: the shortest shared braking time within every axis's acceleration and jerk limits.
  double T2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const AxisLimits& l = limits.axes[i];
    const double v = v1[i];
    if (v == 0.0) continue;
    // Braking a positive velocity needs negative acceleration first, then positive jerk at the
    // end... both signs of a and j occur: the tighter side of each limit counts.
    const double amax = std::min(-l.a_min, l.a_max);
    const double jmax = std::min(-l.j_min, l.j_max);
    T2 = std::max({T2, 1.5 * std::fabs(v) / amax, std::sqrt(6.0 * std::fabs(v) / jmax)});
  }

  // Shared knots: every axis's t_zero inside phase 1, then T1, then the braking segment.
  std::array<double, kMaxStopSegments> knots{};
  int m = 0;
  for (int i = 0; i < n; ++i) {
    if (t_zero[i] > 0.0) knots[m++] = t_zero[i];
  }
  sort_knots(knots, m);
  m = static_cast<int>(
      std::unique(knots.begin(), knots.begin() + m,
                  [](double x, double y) { return std::fabs(x - y) <= 1e-12 * y; }) -
      knots.begin());
  int seg = 0;
  double t0 = 0.0;
  std::array<AxisMotion, kMaxStopAxes> s{};
  std::copy(start.begin(), start.begin() + n, s.begin());
  for (int k = 0; k < m; ++k) {
    const double h = knots[k] - t0;
    if (h <= 0.0) continue;
    for (int i = 0; i < n; ++i) {
      const double j = t0 < t_zero[i] ? jerk[i] : 0.0;
      poly::Coefficients& c = stop.coefficients[seg][i];
      c = {};
      c[0] = s[i].p;
      c[1] = s[i].v * h;
      c[2] = 0.5 * s[i].a * h * h;
      c[3] = j * h * h * h / 6.0;
      s[i].p += s[i].v * h + 0.5 * s[i].a * h * h + j * h * h * h / 6.0;
      s[i].v += s[i].a * h + 0.5 * j * h * h;
      s[i].a += j * h;
      if (j != 0.0 && knots[k] >= t_zero[i]) {
        s[i].a = 0.0;  // exactly zero at its own knot, whatever the rounding
        s[i].v = v1[i];
      }
    }
    stop.durations[seg++] = h;
    t0 = knots[k];
  }
  if (T2 > 0.0) {
    for (int i = 0; i < n; ++i) {
      // x = p1 + v1 T2 (tau - tau^3 + tau^4 / 2): v from v1 to 0, a zero at both ends.
      poly::Coefficients& c = stop.coefficients[seg][i];
      c = {};
      const double w = s[i].v * T2;
      c[0] = s[i].p;
      c[1] = w;
      c[3] = -w;
      c[4] = 0.5 * w;
    }
    stop.durations[seg++] = T2;
  }
  stop.segments = seg;
  stop.duration_s = T1 + T2;

  double worst = 0.0;
  for (int k = 0; k < seg; ++k) {
    for (int i = 0; i < n; ++i) {
      const AxisLimits& l = limits.axes[i];
      const poly::Coefficients& c = stop.coefficients[k][i];
      const double h = stop.durations[k];
      worst = std::max({worst, ratio(c, 1, h, l.v_min, l.v_max), ratio(c, 2, h, l.a_min, l.a_max),
                        ratio(c, 3, h, l.j_min, l.j_max)});
    }
  }
  stop.peak_ratio = worst;
  stop.within_limits = worst <= 1.0 + relative_tolerance;
  return stop;
}

}  // namespace gantry
