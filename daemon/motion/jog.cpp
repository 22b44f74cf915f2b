#include "gantry/motion/jog.hpp"

#include <algorithm>
#include <cmath>
#include <span>

namespace gantry::daemon::motion {

AxisState VelocityRamp::state(double t) const {
  AxisState s{p0, v0, a0, 0.0, 0.0};
  double left = std::max(t, 0.0);
  for (int k = 0; k < 3; ++k) {
    const double h = std::min(left, durations[k]);
    const double j = jerks[k];
    if (h > 0.0) {
      s.p += s.v * h + s.a * h * h / 2.0 + j * h * h * h / 6.0;
      s.v += s.a * h + j * h * h / 2.0;
      s.a += j * h;
    }
    left -= h;
    s.j = j;
    if (left <= 0.0 && h < durations[k]) return s;  // inside phase k
  }
  // Past the end: the final velocity, acceleration 0 (it is 0 up to rounding: made exact).
  s.p += s.v * left;
  s.a = 0.0;
  s.j = 0.0;
  return s;
}

VelocityRamp plan_velocity_ramp(double p, double v, double a, double v1, double a_max,
                                double j_max) {
  VelocityRamp r;
  r.p0 = p;
  r.v0 = v;
  r.a0 = a;
  // The velocity once the acceleration is taken to 0 at full jerk: the ramp's turning point.
  const double v_flat = v + a * std::abs(a) / (2.0 * j_max);
  const double s = v1 >= v_flat ? 1.0 : -1.0;
  const double b0 = s * a;        // the acceleration, counted in the ramp's direction
  const double d = s * (v1 - v);  // the velocity to gain in that direction
  // Without a plateau: (2 ap^2 - b0^2) / 2J = d.
  double ap = std::sqrt(std::max(0.0, (2.0 * j_max * d + b0 * b0) / 2.0));
  double hold = 0.0;
  if (ap > a_max) {
    ap = a_max;
    hold = std::max(0.0, (d - (2.0 * a_max * a_max - b0 * b0) / (2.0 * j_max)) / a_max);
  }
  ap = std::max(ap, b0);  // d >= b0|b0|/2J by the choice of s: only rounding can put it below
  r.durations = {(ap - b0) / j_max, hold, ap / j_max};
  r.jerks = {s * j_max, 0.0, -s * j_max};
  return r;
}

namespace {

// Integral of the position over [t0, t1] of the profile of `phases` from rest at 0, at rest at
// `end` after its last phase (and at 0 before its start).
double position_integral(std::span<const JerkPhase> phases, double end, double t0, double t1) {
  t0 = std::max(t0, 0.0);
  if (!(t1 > t0)) return 0.0;
  AxisState s;
  double integral = 0.0, t = 0.0;
  auto advance = [&s](double h, double j) {
    s.p += h * (s.v + h * (0.5 * s.a + h * j / 6.0));
    s.v += h * (s.a + 0.5 * h * j);
    s.a += h * j;
  };
  for (const JerkPhase& ph : phases) {
    const double start = t, stop = t + ph.duration;
    advance(std::clamp(std::min(stop, t0) - start, 0.0, ph.duration), ph.jerk);  // before t0
    const double h = std::max(0.0, std::min(stop, t1) - std::max(start, t0));
    integral += h * (s.p + h * (0.5 * s.v + h * (s.a / 6.0 + h * ph.jerk / 24.0)));
    advance(h, ph.jerk);
    t = stop;
    if (t >= t1) return integral;
  }
  return integral + end * (t1 - std::max(t, t0));
}

}  // namespace

AxisState RestToRest::state(double t) const {
  if (t >= duration()) return AxisState{p0 + distance, 0.0, 0.0, 0.0, 0.0};
  const std::span<const JerkPhase> phases(curve.phases);
  AxisState hi = jerk_profile_state(phases, t);
  if (!(window > 0.0)) {
    hi.p += p0;
    return hi;
  }
  // The mean over [t - window, t]: each derivative is the difference of the next lower one.
  const AxisState lo = t > window ? jerk_profile_state(phases, t - window) : AxisState{};
  AxisState s;
  s.p = p0 + position_integral(phases, distance, t - window, t) / window;
  s.v = (hi.p - lo.p) / window;
  s.a = (hi.v - lo.v) / window;
  s.j = (hi.a - lo.a) / window;
  return s;
}

RestToRest plan_rest_to_rest(double p0, double distance, double velocity, const JogLimits& l) {
  RestToRest m;
  m.p0 = p0;
  m.distance = distance;
  const double v = std::min(std::abs(velocity), l.v_max);
  m.curve = s_curve(distance, AxisLimits{-v, v, -l.a_max, l.a_max, -l.j_max, l.j_max});
  m.window = std::max(0.0, l.jerk_ramp) * m.curve.duration();
  return m;
}

JogGenerator::JogGenerator(const JogLimits& limits, double period_s, double p)
    : limits_(limits), period_(period_s) {
  state_ = AxisState{p, 0.0, 0.0, 0.0, 0.0};
  ramp_ = plan_velocity_ramp(p, 0.0, 0.0, 0.0, limits.a_max, limits.j_max);
}

void JogGenerator::replan(double v1) {
  ramp_ = plan_velocity_ramp(state_.p, state_.v, state_.a, v1, limits_.a_max, limits_.j_max);
  t_ = 0.0;
}

bool JogGenerator::move_by(double distance, double velocity) {
  const double target = state_.p + distance;
  if (!at_rest() || mode_ == Mode::kStopped || !(distance != 0.0) || !(velocity != 0.0) ||
      !(target >= limits_.min_mm && target <= limits_.max_mm)) {
    return false;
  }
  move_ = plan_rest_to_rest(state_.p, distance, velocity, limits_);
  mode_ = Mode::kDistance;
  t_ = 0.0;
  return true;
}

void JogGenerator::command(double velocity) {
  if (mode_ == Mode::kStopped) return;
  if (mode_ == Mode::kDistance) {
    // The move runs to its end; only a 0 (the jog button let go) ramps it to rest early.
    if (velocity == 0.0) {
      mode_ = Mode::kRampToRest;
      commanded_ = 0.0;
      replan(0.0);
    }
    return;
  }
  const double v1 = std::clamp(velocity, -limits_.v_max, limits_.v_max);
  if (v1 == commanded_) return;  // the same command again (the dead-man's refresh)
  commanded_ = v1;
  mode_ = v1 == 0.0 ? Mode::kRampToRest : Mode::kMoving;
  replan(v1);
}

void JogGenerator::stop() {
  if (mode_ == Mode::kStopped) return;
  const bool ramping_to_rest = mode_ == Mode::kRampToRest;
  mode_ = Mode::kStopped;
  commanded_ = 0.0;
  if (!ramping_to_rest) replan(0.0);  // a ramp to rest already under way is the stop
}

double JogGenerator::stop_position() const {
  const VelocityRamp r =
      plan_velocity_ramp(state_.p, state_.v, state_.a, 0.0, limits_.a_max, limits_.j_max);
  return r.state(r.duration()).p;
}

double JogGenerator::stop_time() const {
  return plan_velocity_ramp(state_.p, state_.v, state_.a, 0.0, limits_.a_max, limits_.j_max)
      .duration();
}

AxisState JogGenerator::next() {
  if (mode_ == Mode::kDistance) {
    // Inside the soft limits by construction: the move lies between its start and its target.
    t_ += period_;
    state_ = move_.state(t_);
    return state_;
  }
  AxisState n = ramp_.state(t_ + period_);
  if (mode_ == Mode::kMoving) {
    // Look one cycle ahead: the stop from there must end inside the soft limits.
    const VelocityRamp stop = plan_velocity_ramp(n.p, n.v, n.a, 0.0, limits_.a_max, limits_.j_max);
    const double end = stop.state(stop.duration()).p;
    if (end < limits_.min_mm || end > limits_.max_mm) {
      limited_ = true;
      mode_ = Mode::kStopped;
      commanded_ = 0.0;
      replan(0.0);
      n = ramp_.state(period_);
    }
  }
  t_ += period_;
  state_ = n;
  if (at_rest()) {
    state_.v = state_.a = state_.j = 0.0;  // at rest: exactly
  }
  return state_;
}

}  // namespace gantry::daemon::motion
