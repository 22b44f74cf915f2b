#include "motion/jog.hpp"

#include <algorithm>
#include <cmath>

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

JogGenerator::JogGenerator(const JogLimits& limits, double period_s, double p)
    : limits_(limits), period_(period_s) {
  state_ = AxisState{p, 0.0, 0.0, 0.0, 0.0};
  ramp_ = plan_velocity_ramp(p, 0.0, 0.0, 0.0, limits.a_max, limits.j_max);
}

void JogGenerator::replan(double v1) {
  ramp_ = plan_velocity_ramp(state_.p, state_.v, state_.a, v1, limits_.a_max, limits_.j_max);
  t_ = 0.0;
}

void JogGenerator::command(double velocity) {
  if (mode_ == Mode::kStopped) return;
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
