#include "gantry/motion/feed_rate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gantry::daemon::motion {

namespace {

// Peaks below this do not move the axis: p' = 0 everywhere, so p'' and p''' are 0 too and the
// rate cannot push any derivative of that axis.
constexpr double kStill = 1e-12;
// r' this small counts as none (no brake phase).
constexpr double kNoSlope = 1e-15;
// An axis that does not move allows any ramp; this stands for "no bound" and keeps times finite.
constexpr double kUnbounded = 1e9;

double symmetric(double lo, double hi) { return std::min(std::fabs(lo), std::fabs(hi)); }

// Advances `s` by dt under its constant r'' (s.ddr): exact, a cubic in dt.
FeedState advance(FeedState s, double dt) {
  s.tau += s.r * dt + s.dr * dt * dt / 2 + s.ddr * dt * dt * dt / 6;
  s.r += s.dr * dt + s.ddr * dt * dt / 2;
  s.dr += s.ddr * dt;
  return s;
}

}  // namespace

const char* to_string(FeedBound b) {
  switch (b) {
    case FeedBound::kNone:
      return "none";
    case FeedBound::kVelocity:
      return "velocity";
    case FeedBound::kAcceleration:
      return "acceleration";
    case FeedBound::kJerk:
      return "jerk";
  }
  return "?";
}

double FeedEnvelope::clamp(double rate) const {
  return std::clamp(rate, 0.0, std::max(0.0, max_rate));
}

FeedEnvelope feed_envelope(std::span<const double> peak_v, std::span<const double> peak_a,
                           std::span<const double> peak_j, const Limits& machine) {
  FeedEnvelope e;
  e.axes = static_cast<int>(std::min({peak_v.size(), peak_a.size(), peak_j.size(),
                                      machine.axes.size(), std::size_t{protocol::kMaxAxes}}));
  e.steady_rate = kMaxOverride / kFeedReserve;
  for (int i = 0; i < e.axes; ++i) {
    const AxisLimits& l = machine.axes[i];
    e.peak_v[i] = std::fabs(peak_v[i]);
    e.peak_a[i] = std::fabs(peak_a[i]);
    e.peak_j[i] = std::fabs(peak_j[i]);
    e.limit_v[i] = symmetric(l.v_min, l.v_max);
    e.limit_a[i] = symmetric(l.a_min, l.a_max);
    e.limit_j[i] = symmetric(l.j_min, l.j_max);
    if (e.peak_v[i] < kStill) continue;
    // Steady at rate r: |v| <= peak_v r, |a| <= peak_a r^2, |j| <= peak_j r^3.
    const double by[3] = {e.limit_v[i] / e.peak_v[i],
                          e.peak_a[i] > 0 ? std::sqrt(e.limit_a[i] / e.peak_a[i]) : kUnbounded,
                          e.peak_j[i] > 0 ? std::cbrt(e.limit_j[i] / e.peak_j[i]) : kUnbounded};
    for (int k = 0; k < 3; ++k) {
      if (by[k] < e.steady_rate) {
        e.steady_rate = by[k];
        e.axis = i;
        e.bound = static_cast<FeedBound>(k + 1);
      }
    }
  }
  // In whole percent, as the protocol says it (ACCEPTED, STATUS): rounded down.
  e.max_rate = std::floor(std::min(kMaxOverride, kFeedReserve * e.steady_rate) * 100 + 1e-9) / 100;
  return e;
}

RampBounds ramp_bounds(const FeedEnvelope& e, double top) {
  if (!(top <= e.max_rate * (1 + 1e-12))) return {};
  return headroom_bounds(e, top);
}

RampBounds headroom_bounds(const FeedEnvelope& e, double top) {
  if (!(top >= 0)) return {};
  RampBounds b{kUnbounded, kUnbounded};
  // During the ramp 0 <= r <= top. |a| <= peak_a top^2 + peak_v |r'|: r' takes what the
  // acceleration leaves, and at most half of what the jerk leaves (|j| <= peak_j top^3
  // + 3 peak_a top |r'| + peak_v |r''|); r'' takes the rest of the jerk's headroom.
  for (int i = 0; i < e.axes; ++i) {
    if (e.peak_v[i] < kStill) continue;
    const double head_a = e.limit_a[i] - e.peak_a[i] * top * top;
    const double head_j = e.limit_j[i] - e.peak_j[i] * top * top * top;
    if (head_a <= 0 || head_j <= 0) return {};
    double d1 = head_a / e.peak_v[i];
    if (e.peak_a[i] * top > 0) d1 = std::min(d1, head_j / (6 * e.peak_a[i] * top));
    b.d1 = std::min(b.d1, d1);
  }
  for (int i = 0; i < e.axes; ++i) {
    if (e.peak_v[i] < kStill) continue;
    const double head_j = e.limit_j[i] - e.peak_j[i] * top * top * top;
    b.d2 = std::min(b.d2, (head_j - 3 * e.peak_a[i] * top * b.d1) / e.peak_v[i]);
  }
  if (!(b.d1 > 0) || !(b.d2 > 0)) return {};
  return b;
}

double start_rate(double commanded, double max_rate) {
  if (commanded >= 1.0 && max_rate < 1.0) return 1.0;
  if (max_rate <= 0.0) return 1.0;  // nothing is known to be adjustable: as planned
  return std::clamp(commanded, 0.0, std::max(0.0, max_rate));
}

double ramp_time(double from, double target, const RampBounds& b) {
  const double delta = std::fabs(target - from);
  if (delta == 0) return 0.0;
  if (!(b.d1 > 0) || !(b.d2 > 0)) return std::numeric_limits<double>::infinity();
  if (delta >= b.d1 * b.d1 / b.d2) return delta / b.d1 + b.d1 / b.d2;
  return 2 * std::sqrt(delta / b.d2);
}

FeedProfile FeedProfile::constant(double tau0, double rate) {
  FeedProfile p;
  p.count_ = 1;
  p.phases_[0].start = {tau0, rate, 0.0, 0.0};
  p.target_ = rate;
  return p;
}

void FeedProfile::push(FeedState& s, double& t, double ddr, double dt, double bound) {
  s.ddr = ddr;
  phases_[count_++] = {t, s, bound};
  s = advance(s, dt);
  t += dt;
}

void FeedProfile::push_s_ramp(FeedState& s, double& t, double target, const RampBounds& b) {
  const double delta = target - s.r;
  if (delta != 0.0) {
    // The jerk-limited S-ramp of r: r'' = +-d2 for t1, r' = +-d1 for t2 (if r' reaches d1), then
    // r'' = -+d2 for t1, ending with r' = 0 at the target.
    const double mag = std::fabs(delta), sign = delta > 0 ? 1.0 : -1.0;
    const bool cruise = mag >= b.d1 * b.d1 / b.d2;
    const double t1 = cruise ? b.d1 / b.d2 : std::sqrt(mag / b.d2);
    const double t2 = cruise ? mag / b.d1 - b.d1 / b.d2 : 0.0;
    d1_ = std::max(d1_, b.d1);
    push(s, t, sign * b.d2, t1, b.d2);
    if (t2 > 0) push(s, t, 0.0, t2, b.d2);
    push(s, t, -sign * b.d2, t1, b.d2);
  }
  // From here the target, exactly (the sums above carry rounding of ~1e-16).
  s.r = target;
  s.dr = 0.0;
  push(s, t, 0.0, 0.0, 0.0);
  end_ = t;
  target_ = target;
}

bool FeedProfile::change(const FeedState& from, double target, const FeedEnvelope& e,
                         double brake_d2, FeedProfile& out) {
  FeedProfile p;
  FeedState s{from.tau, from.r, from.dr, 0.0};
  double t = 0.0;
  // A ramp under way: first r' to 0 at that ramp's r'' bound. Braking at the full bound changes
  // r the least, so r stays between where the ramp began and its target: within its bounds.
  if (std::fabs(s.dr) > kNoSlope) {
    if (!(brake_d2 > 0)) return false;
    p.push(s, t, s.dr > 0 ? -brake_d2 : brake_d2, std::fabs(s.dr) / brake_d2, brake_d2);
  }
  s.dr = 0.0;
  RampBounds b;
  if (target != s.r) {
    b = ramp_bounds(e, std::max(s.r, target));
    if (!(b.d1 > 0) || !(b.d2 > 0)) return false;
  }
  p.push_s_ramp(s, t, target, b);
  out = p;
  return true;
}

bool FeedProfile::ramp_after(const FeedState& from, double wait, double target, const RampBounds& b,
                             FeedProfile& out) {
  if (std::fabs(from.dr) > kNoSlope || !(wait >= 0)) return false;
  if (target != from.r && (!(b.d1 > 0) || !(b.d2 > 0))) return false;
  FeedProfile p;
  FeedState s{from.tau, from.r, 0.0, 0.0};
  double t = 0.0;
  // The wait runs at the rate in force, as if nothing had changed (bound 0: a change during it
  // needs no brake).
  if (wait > 0) p.push(s, t, 0.0, wait, 0.0);
  p.push_s_ramp(s, t, target, b);
  out = p;
  return true;
}

int FeedProfile::phase_at(double t) const {
  int k = 0;
  while (k + 1 < count_ && phases_[k + 1].t0 <= t) ++k;
  return k;
}

Interval FeedProfile::ddr_range(double t0, double t1) const {
  const int first = phase_at(t0);
  Interval out{phases_[first].start.ddr, phases_[first].start.ddr};
  for (int k = first + 1; k < count_ && phases_[k].t0 <= t1; ++k) {
    out.lo = std::min(out.lo, phases_[k].start.ddr);
    out.hi = std::max(out.hi, phases_[k].start.ddr);
  }
  return out;
}

FeedState FeedProfile::at(double t) const {
  const Phase& ph = phases_[phase_at(t)];
  FeedState s = advance(ph.start, std::max(0.0, t - ph.t0));
  // Within a ramp to rest, rounding must not let the rate dip below 0 (the path backwards).
  if (s.r < 0) s.r = 0;
  return s;
}

}  // namespace gantry::daemon::motion
