#pragma once
// The controlled stop: from every axis's current position, velocity and acceleration to rest,
// within the velocity, acceleration and jerk limits, never an instant halt, all axes at rest at
// the same instant. Two phases, both in closed form:
//   1. each axis takes its acceleration to zero at its full jerk limit (constant jerk, for
//      |a| / J): the least velocity an acceleration can still add before it is gone (a|a| / 2J)
//      — then it coasts at that velocity until the slowest axis has done the same;
//   2. every axis brakes from its velocity to rest along a cubic velocity profile
//      v(tau) = v1 (1 - 3 tau^2 + 2 tau^3), sharing one duration T2 chosen as the shortest with
//      peak acceleration 1.5 |v1| / T2 and peak jerk 6 |v1| / T2^2 within every axis's limits.
// A single quintic from (p, v, a) to rest (the first idea) cannot do this: its jerk is one
// polynomial, and from states a jerk-limited move passes through it overshoots the jerk limit by
// a factor of 2-3 whatever its duration. Acceleration stays continuous; jerk may step at the
// phase boundaries, within its limit. Fixed-size storage and no allocation: any thread may run it.

#include <array>
#include <span>

#include "gantry/planner.hpp"
#include "gantry/polynomial.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

// The most axes a stop plans for: fixed-size storage, so the RT loop can plan one without
// allocating. The daemon's axis count (protocol::kMaxAxes) must not exceed it (checked there).
inline constexpr int kMaxStopAxes = 6;
inline constexpr int kMaxStopSegments = kMaxStopAxes + 2;

struct AxisMotion {
  double p = 0.0;  // [mm]
  double v = 0.0;  // [mm/s]
  double a = 0.0;  // [mm/s^2]
};

struct ControlledStop {
  int axes = 0;
  int segments = 0;  // shared knots, as a Trajectory: 0 when already at rest
  std::array<double, kMaxStopSegments> durations{};
  // Normalised coefficients (tau in [0, 1] per segment, lowest degree first) per segment, axis.
  std::array<std::array<poly::Coefficients, kMaxStopAxes>, kMaxStopSegments> coefficients{};
  double duration_s = 0.0;
  // Largest |peak| / limit over every axis, quantity and segment (exact, from the roots of the
  // derivatives). Above 1: the start state is one no jerk-limited motion can stop from inside
  // the limits (e.g. at the velocity limit and still accelerating); the stop is still a ramp, the
  // caller decides (e.g. let the drives quick-stop).
  double peak_ratio = 0.0;
  bool within_limits = false;

  // State of one axis at time t (clamped to [0, duration]; at rest at the end position after).
  AxisState state(int axis, double t) const;
  double end_position(int axis) const { return state(axis, duration_s).p; }
  // The stop as a Trajectory (allocates), for check_limits, extrema or sampling.
  Trajectory to_trajectory() const;
};

// `start` holds one entry per axis (at most kMaxStopAxes), `limits` at least as many axes.
ControlledStop plan_controlled_stop(std::span<const AxisMotion> start, const Limits& limits,
                                    double relative_tolerance = 1e-9);

}  // namespace gantry
