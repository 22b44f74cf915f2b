#include "gantry/sim/axis_model.hpp"

#include <cmath>
#include <numbers>

namespace gantry::sim {

AxisModel::AxisModel(const AxisParams& params)
    : p_(params),
      wb_(2.0 * std::numbers::pi * params.bandwidth_hz),
      ws_(2.0 * std::numbers::pi * params.mode_hz) {
  x_ = p_.initial_position_mm;
  demand_ = x_;
  last_demand_ = x_;
}

void AxisModel::hold() {
  ramping_ = false;
  demand_ = x_;
}

double AxisModel::rigid_velocity() const {
  // In the first order loop the velocity is not a state but follows from the position error.
  return p_.loop_order == 1 ? wb_ * (demand_ - x_) : v_;
}

void AxisModel::start_ramp_stop() {
  ramp_velocity_ = rigid_velocity();
  // Start the ramp from where the loop's steady lag puts the demand at this velocity, so that the
  // stop begins without a jump in the loop's command.
  const double lag =
      p_.loop_order == 1 ? ramp_velocity_ / wb_ : 2.0 * p_.loop_damping * ramp_velocity_ / wb_;
  demand_ = x_ + lag;
  ramping_ = true;
}

bool AxisModel::at_rest() const {
  if (ramping_) return false;
  // Half a count of position error and a few counts per second: below what the encoder resolves.
  const double count = 1.0 / p_.counts_per_mm;
  return std::abs(demand_ - x_) < 0.5 * count && std::abs(rigid_velocity()) < 5.0 * count;
}

AxisModel::State AxisModel::derivative(const State& s, double r) const {
  State d{};
  double a = 0.0;
  if (p_.loop_order == 1) {
    d.x = wb_ * (r - s.x);
    a = -wb_ * d.x;  // demand constant over the step; its jumps are handled in step()
  } else {
    a = wb_ * wb_ * (r - s.x) - 2.0 * p_.loop_damping * wb_ * s.v;
    d.x = s.v;
  }
  d.v = a;
  // Base excitation: the carriage's acceleration drives the mode with the opposite sign.
  d.q = s.qd;
  d.qd = -ws_ * ws_ * s.q - 2.0 * p_.mode_damping * ws_ * s.qd - a;
  return d;
}

void AxisModel::step(double dt) {
  if (ramping_) {
    // Decelerate the demand from the velocity the axis had when the stop began.
    const double dv = p_.quick_stop_decel_mm_s2 * dt;
    if (std::abs(ramp_velocity_) <= dv) {
      demand_ += 0.5 * ramp_velocity_ * dt;
      ramp_velocity_ = 0.0;
      ramping_ = false;
    } else {
      const double v_next = ramp_velocity_ - std::copysign(dv, ramp_velocity_);
      demand_ += 0.5 * (ramp_velocity_ + v_next) * dt;
      ramp_velocity_ = v_next;
    }
  }
  if (p_.loop_order == 1) {
    // A demand jump makes the first order loop's velocity jump by wb * dr: an acceleration impulse
    // that kicks the structural mode's velocity by the opposite amount.
    qd_ -= wb_ * (demand_ - last_demand_);
  }
  last_demand_ = demand_;

  const State s0{x_, v_, q_, qd_};
  auto add = [](const State& s, const State& d, double h) {
    return State{s.x + h * d.x, s.v + h * d.v, s.q + h * d.q, s.qd + h * d.qd};
  };
  const State k1 = derivative(s0, demand_);
  const State k2 = derivative(add(s0, k1, dt / 2), demand_);
  const State k3 = derivative(add(s0, k2, dt / 2), demand_);
  const State k4 = derivative(add(s0, k3, dt), demand_);
  x_ += dt / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x);
  v_ += dt / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
  q_ += dt / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
  qd_ += dt / 6 * (k1.qd + 2 * k2.qd + 2 * k3.qd + k4.qd);
  if (p_.loop_order == 1) v_ = wb_ * (demand_ - x_);
}

}  // namespace gantry::sim
