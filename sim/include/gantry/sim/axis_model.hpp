#pragma once
// One simulated axis: a closed position loop (what the servo drive does with its position demand)
// carrying a lightly damped structural mode (the gantry beam swinging on the carriage). The
// measured position is the rigid position plus the mode's deflection, so a master can see residual
// vibration after a move in 0x6064 exactly as an encoder on a flexible structure would show it.
//
// Pure numerics: no clock. The owner calls step() with a fixed sub-step.

#include <cstdint>

namespace gantry::sim {

struct AxisParams {
  double counts_per_mm = 1000.0;  // drive units per mm (0x607A/0x6064 are in counts)
  int loop_order = 2;             // 1: x' = wb (r - x); 2: critically-ish damped 2nd order loop
  double bandwidth_hz = 20.0;     // position loop bandwidth (1st order: corner; 2nd: natural freq)
  double loop_damping = 0.9;      // damping ratio of the 2nd order loop
  double mode_hz = 15.0;          // structural mode natural frequency
  double mode_damping = 0.02;     // structural mode damping ratio
  double quick_stop_decel_mm_s2 = 2000.0;  // deceleration of the quick stop ramp
  std::int64_t substep_ns = 100'000;       // fixed integration step (0.1 ms)
  double initial_position_mm = 0.0;
};

class AxisModel {
 public:
  explicit AxisModel(const AxisParams& params);

  // Position demand (mm), held constant over the following sub-steps.
  void set_demand(double mm) { demand_ = mm; }
  double demand() const { return demand_; }

  // Demand equals the rigid position: the loop holds where the axis is (brake / standstill).
  void hold();

  // Starts a ramp that takes the demand from the current rigid velocity to rest at the quick stop
  // deceleration; the ramp overrides set_demand() until cancel_ramp().
  void start_ramp_stop();
  void cancel_ramp() { ramping_ = false; }
  bool ramping() const { return ramping_; }
  // True when the ramp (if any) has ended and the rigid axis is practically at rest.
  bool at_rest() const;

  // Advances the state by dt seconds (RK4 on the linear model, demand held over the step).
  void step(double dt);

  double rigid_position() const { return x_; }
  double rigid_velocity() const;
  double deflection() const { return q_; }
  double measured_position() const { return x_ + q_; }
  const AxisParams& params() const { return p_; }

 private:
  struct State {
    double x, v, q, qd;
  };
  State derivative(const State& s, double r) const;

  AxisParams p_;
  double wb_;  // loop bandwidth, rad/s
  double ws_;  // structural mode, rad/s
  double x_ = 0.0, v_ = 0.0, q_ = 0.0, qd_ = 0.0;
  double demand_ = 0.0;
  double last_demand_ = 0.0;
  bool ramping_ = false;
  double ramp_velocity_ = 0.0;
};

}  // namespace gantry::sim
