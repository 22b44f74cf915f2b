// The 7-phase S-curve (s_curve.hpp), for a move in the positive direction; a negative move is
// the mirror image with the limits swapped.
//
// A move is an acceleration from rest to the peak velocity w, a cruise at w, and a deceleration
// back to rest. Changing the velocity by w with the acceleration starting and ending at zero
// is fastest with the acceleration as a trapezoid whose flanks have the jerk limits as slopes
// and whose height is the acceleration limit, or a triangle lower than it when w is too small
// for the limit to be reached. The distance covered by both changes grows monotonically with w,
// so the fastest move has w at the velocity limit (with a cruise making up the rest of the
// distance) or, for shorter moves, the w whose changes alone cover the distance.

#include "gantry/s_curve.hpp"

#include <algorithm>
#include <cmath>

namespace gantry {

namespace {

// The acceleration trapezoid of one velocity change: rises over `rise`, holds over `hold`,
// falls over `fall`, to the height `peak`.
struct Trapezoid {
  double rise = 0.0, hold = 0.0, fall = 0.0, peak = 0.0;
  double duration() const { return rise + hold + fall; }
  // Integral of t a(t) over the trapezoid, t from its start.
  double first_moment() const {
    return peak * (rise * rise / 3.0 + hold * (rise + 0.5 * hold) +
                   0.5 * fall * (rise + hold + fall / 3.0));
  }
};

// The fastest change of velocity by w >= 0 with |a| <= a_lim, rising with jerk j_rise and
// falling with jerk j_fall (magnitudes).
Trapezoid velocity_change(double w, double a_lim, double j_rise, double j_fall) {
  const double k = 1.0 / j_rise + 1.0 / j_fall;  // time per unit of peak acceleration
  const double saturated = 0.5 * a_lim * a_lim * k;
  Trapezoid t;
  t.peak = w >= saturated ? a_lim : std::sqrt(2.0 * w / k);
  t.rise = t.peak / j_rise;
  t.fall = t.peak / j_fall;
  t.hold = w >= saturated ? (w - saturated) / a_lim : 0.0;
  return t;
}

struct Positive {
  double v, a_acc, a_dec, j_up, j_down;  // all magnitudes
};

// Distance of the acceleration to w and of the deceleration from w.
// Accelerating: v(T) = w, so the distance is w T - integral of t a(t).
// Decelerating from w: the distance is the integral of t |a(t)|.
double changes_distance(double w, const Positive& l, Trapezoid& acc, Trapezoid& dec) {
  acc = velocity_change(w, l.a_acc, l.j_up, l.j_down);
  dec = velocity_change(w, l.a_dec, l.j_down, l.j_up);
  return w * acc.duration() - acc.first_moment() + dec.first_moment();
}

}  // namespace

double SCurve::duration() const {
  double t = 0.0;
  for (const JerkPhase& p : phases) t += p.duration;
  return t;
}

SCurve s_curve(double distance, const AxisLimits& limits) {
  SCurve s;
  s.distance = distance;
  if (!(distance != 0.0)) return s;
  const bool up = distance > 0.0;
  // The limits as seen by the move in its own direction.
  const Positive l =
      up ? Positive{limits.v_max, limits.a_max, -limits.a_min, limits.j_max, -limits.j_min}
         : Positive{-limits.v_min, -limits.a_min, limits.a_max, -limits.j_min, limits.j_max};
  const double d = std::fabs(distance);
  Trapezoid acc, dec;
  double w = l.v;
  if (changes_distance(w, l, acc, dec) > d) {
    // No cruise: bisect the monotone distance of the two changes down to the last bit.
    double lo = 0.0, hi = l.v;
    for (int it = 0; it < 2000; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      (changes_distance(mid, l, acc, dec) > d ? hi : lo) = mid;
    }
    w = lo;
  }
  const double cruise = std::max(0.0, (d - changes_distance(w, l, acc, dec)) / w);
  const double sign = up ? 1.0 : -1.0;
  s.phases = {JerkPhase{acc.rise, sign * l.j_up},    JerkPhase{acc.hold, 0.0},
              JerkPhase{acc.fall, -sign * l.j_down}, JerkPhase{cruise, 0.0},
              JerkPhase{dec.rise, -sign * l.j_down}, JerkPhase{dec.hold, 0.0},
              JerkPhase{dec.fall, sign * l.j_up}};
  s.peak_velocity = sign * w;
  return s;
}

AxisState jerk_profile_state(std::span<const JerkPhase> phases, double t) {
  AxisState s;
  double left = std::max(0.0, t);
  for (const JerkPhase& ph : phases) {
    const double h = std::min(left, ph.duration);
    const double j = ph.jerk;
    s.p += h * (s.v + h * (0.5 * s.a + h * j / 6.0));
    s.v += h * (s.a + 0.5 * h * j);
    s.a += h * j;
    s.j = j;
    left -= h;
    if (left <= 0.0) break;
  }
  if (left > 0.0) s.j = 0.0;  // past the end: at rest
  return s;
}

double jerk_limited_optimum(std::span<const double> from, std::span<const double> to,
                            const Limits& limits) {
  double t = 0.0;
  for (std::size_t a = 0; a < from.size() && a < to.size() && a < limits.axes.size(); ++a) {
    t = std::max(t, s_curve(to[a] - from[a], limits.axes[a]).duration());
  }
  return t;
}

}  // namespace gantry
