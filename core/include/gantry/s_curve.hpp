#pragma once
// The jerk-limited time optimum of one axis moving rest to rest: the 7-phase S-curve. Jerk is
// bang-bang (+, 0, -, 0, -, 0, + for a move in the positive direction): the acceleration rises
// to its peak, holds, falls to zero at the peak velocity, the velocity holds (cruise), and the
// deceleration mirrors the acceleration with its own limits. Limits may be asymmetric. It is
// what Ruckig returns for such a move, the reference against which the continuous-jerk
// point-to-point plans are measured (their ratio to it is the price of continuous jerk), and the
// raw material of those plans (point_to_point.hpp). Pure computation, no allocation.

#include <array>
#include <span>

#include "gantry/planner.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

// A stretch of constant jerk.
struct JerkPhase {
  double duration = 0.0;  // [s], >= 0
  double jerk = 0.0;      // [mm/s^3]
};

struct SCurve {
  // In time order: jerk-up, constant acceleration, jerk-down, cruise, jerk-down, constant
  // deceleration, jerk-up (signs for a positive move; a negative one has them all flipped).
  // Phases a move does not need have zero duration.
  std::array<JerkPhase, 7> phases{};
  double distance = 0.0;       // signed displacement [mm]
  double peak_velocity = 0.0;  // signed, the cruise velocity or the velocity at the turn
  double duration() const;
};

// The time-optimal rest-to-rest move of one axis over `distance` (signed) within `limits`
// (min < 0 < max, as validate_limits() checks; not checked here). The phase durations are
// closed-form given the peak velocity; the peak velocity is the limit, or else the unique root
// of the monotone distance function, found by bisection to the last bit.
SCurve s_curve(double distance, const AxisLimits& limits);

// Position, velocity, acceleration and jerk at time t of a profile that starts at rest at 0 and
// applies `phases` one after another (t clamped to [0, total duration]; the snap is zero). Plain
// propagation: after a cruise of hours the rounding of the acceleration before it shows in the
// position at about 1e-9 relative.
AxisState jerk_profile_state(std::span<const JerkPhase> phases, double t);

// The jerk-limited optimum of a rest-to-rest move between two points: the duration of the
// slowest axis's S-curve (what Ruckig returns for the move with time synchronisation). `from`
// and `to` have one value per axis, `limits` one entry per axis.
double jerk_limited_optimum(std::span<const double> from, std::span<const double> to,
                            const Limits& limits);

}  // namespace gantry
