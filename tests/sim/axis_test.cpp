// The axis model: it settles on a target, and a step leaves a decaying oscillation at the
// structural mode's frequency.
#include <cmath>
#include <numbers>

#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

struct Ringing {
  double frequency_hz = 0;
  double damping = 0;
  int crossings = 0;
};

// Frequency from the zero crossings of (measured - target), damping from the decay of the peaks
// (logarithmic decrement), after the loop's own transient has died out.
Ringing measure_ringing(AxisModel& axis, double target, double t_start, double t_end) {
  const double dt = 1e-4;
  std::vector<double> crossings;
  std::vector<double> peaks;
  double prev = axis.measured_position() - target;
  double peak = 0;
  for (double t = 0; t < t_end; t += dt) {
    axis.step(dt);
    const double e = axis.measured_position() - target;
    if (t >= t_start) {
      if ((prev < 0) != (e < 0)) {
        // Linear interpolation of the crossing instant.
        crossings.push_back(t - dt * e / (e - prev));
        if (peak > 0) peaks.push_back(peak);
        peak = 0;
      }
      peak = std::max(peak, std::abs(e));
    }
    prev = e;
  }
  Ringing r;
  r.crossings = static_cast<int>(crossings.size());
  if (crossings.size() >= 3) {
    const double half_periods = static_cast<double>(crossings.size() - 1);
    r.frequency_hz = half_periods / (2.0 * (crossings.back() - crossings.front()));
  }
  if (peaks.size() >= 4) {
    // Peaks of alternate half cycles are half a period apart: delta per half cycle.
    const double n = static_cast<double>(peaks.size() - 1);
    const double delta = 2.0 * std::log(peaks.front() / peaks.back()) / n;
    r.damping = delta / std::sqrt(4 * std::numbers::pi * std::numbers::pi + delta * delta);
  }
  return r;
}

TEST(AxisModel, StepShowsDecayingOscillationAtTheModeFrequency) {
  for (int order : {1, 2}) {
    for (double f : {8.0, 15.0, 30.0}) {
      AxisParams p;
      p.loop_order = order;
      p.bandwidth_hz = 40.0;
      p.mode_hz = f;
      p.mode_damping = 0.02;
      AxisModel axis(p);
      axis.set_demand(10.0);
      const Ringing r = measure_ringing(axis, 10.0, 0.3, 2.0);
      ASSERT_GE(r.crossings, 10) << "order " << order << ", " << f << " Hz: no ringing";
      const double damped = f * std::sqrt(1 - 0.02 * 0.02);
      EXPECT_NEAR(r.frequency_hz, damped, 0.1 * damped) << "order " << order << ", " << f << " Hz";
      EXPECT_NEAR(r.damping, 0.02, 0.01) << "order " << order << ", " << f << " Hz";
    }
  }
}

TEST(AxisModel, SettlesOnTheTarget) {
  AxisParams p;
  p.mode_damping = 0.05;
  AxisModel axis(p);
  axis.set_demand(-3.25);
  for (int i = 0; i < 40000; ++i) axis.step(1e-4);  // 4 s
  EXPECT_NEAR(axis.measured_position(), -3.25, 1e-3);
  EXPECT_NEAR(axis.rigid_position(), -3.25, 1e-6);
  EXPECT_NEAR(axis.rigid_velocity(), 0.0, 1e-6);
}

TEST(AxisModel, ResidualVibrationVisibleIn0x6064AfterACspMove) {
  // Through the drive: a 1 s move streamed as setpoints, then the TPDO'd position keeps swinging
  // around the end point at the configured frequency.
  DriveConfig c = bench_config();
  c.axis.mode_hz = 12.0;
  c.axis.mode_damping = 0.02;
  Bench b(c);
  ASSERT_EQ(b.write(0x6065, 0, 0xFFFFFFFF, 4), 0u);
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  // Trapezoid-free move: constant velocity 50 mm/s for 200 ms, then stop (an abrupt end).
  std::int32_t target = 0;
  for (int i = 0; i < 200; ++i) {
    target += 50;
    b.rpdo1(0x0F, target);
    b.sync();
    b.run_ms(1);
  }
  std::vector<double> crossing_times;
  std::int32_t prev = b.drive.actual_position() - target;
  for (int i = 0; i < 1000; ++i) {
    b.rpdo1(0x0F, target);
    b.sync();
    b.run_ms(1);
    b.take();
    const std::int32_t e = b.drive.actual_position() - target;
    if (i > 100 && (prev < 0) != (e < 0)) crossing_times.push_back(b.now * 1e-9);
    if (e != 0) prev = e;
  }
  ASSERT_GE(crossing_times.size(), 8u);
  const double f =
      (crossing_times.size() - 1) / (2.0 * (crossing_times.back() - crossing_times.front()));
  EXPECT_NEAR(f, 12.0, 1.2);
}

TEST(AxisModel, RampStopDeceleratesAtTheConfiguredRate) {
  AxisParams p;
  p.loop_order = 1;
  p.quick_stop_decel_mm_s2 = 1000.0;
  p.mode_damping = 0.5;
  AxisModel axis(p);
  // Cruise at 20 mm/s: the demand runs ahead of the axis.
  for (int i = 0; i < 5000; ++i) {
    axis.set_demand(axis.demand() + 20.0 * 1e-4);
    axis.step(1e-4);
  }
  EXPECT_NEAR(axis.rigid_velocity(), 20.0, 0.3);  // sampled one sub-step late
  const double x0 = axis.rigid_position();
  axis.start_ramp_stop();
  int steps = 0;
  while (!axis.at_rest() && steps < 100000) {
    axis.step(1e-4);
    ++steps;
  }
  // v^2 / 2a = 0.2 mm of ramp, plus the first order lag v / wb (20 / 125.7 = 0.16 mm).
  EXPECT_NEAR(axis.rigid_position() - x0, 0.2 + 20.0 / (2 * std::numbers::pi * 20.0), 0.01);
  EXPECT_GT(steps * 1e-4, 0.02);  // at least the 20 ms of the ramp
  EXPECT_LT(steps * 1e-4, 0.3);
}

}  // namespace
}  // namespace gantry::sim::test
