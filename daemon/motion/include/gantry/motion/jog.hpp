#pragma once
// Jog (PLCopen MC_Jog): one axis moves at a commanded velocity, started and stopped on a
// jerk-limited velocity ramp, and never beyond its soft limits. Pure and fixed-size: the RT loop
// runs it once per cycle, with no allocation.
//
// The ramp from (v0, a0) to (v1, a = 0) has at most three phases of constant jerk: jerk s J
// until the acceleration is s A' (A' <= A), then A' held, then jerk -s J down to 0, where the
// direction s is the sign of v1 minus the velocity the axis reaches if its acceleration is taken
// to 0 at once (v0 + a0 |a0| / 2J). Everything in closed form (docs/jog.md).
//
// The soft limits hold by an invariant: the state the axis is in always has a stop ramp (to
// v = 0) that ends inside [min, max]. Each cycle the generator looks one cycle ahead; when the
// stop from the next state would end outside, it follows the stop from the present state
// instead (which, by the invariant, ends inside). A jog from rest inside the limits therefore
// never crosses them, whatever it is told.
//
// A jog by distance (MC_Jog's inch, MC_MoveRelative) is one rest-to-rest move of exactly D:
// core's S-curve at the commanded velocity, averaged over a sliding window of jerk_ramp x its
// duration as the point-to-point moves of jobs are, so that its jerk is continuous too
// (RestToRest). Its stop ramp is the same velocity ramp to rest.

#include <array>

#include "gantry/planner.hpp"
#include "gantry/s_curve.hpp"
#include "gantry/trajectory.hpp"

namespace gantry::daemon::motion {

// A velocity ramp of up to three constant-jerk phases from (p0, v0, a0).
struct VelocityRamp {
  double p0 = 0.0, v0 = 0.0, a0 = 0.0;
  std::array<double, 3> durations{};  // [s]
  std::array<double, 3> jerks{};      // [mm/s^3]
  double duration() const { return durations[0] + durations[1] + durations[2]; }
  // The state at time t from the start (after the end: moving at the final velocity).
  AxisState state(double t) const;
};

// The ramp from (p, v, a) to velocity v1 with acceleration 0, within |a| <= a_max, |j| <= j_max.
VelocityRamp plan_velocity_ramp(double p, double v, double a, double v1, double a_max,
                                double j_max);

struct JogLimits {
  double min_mm = 0.0, max_mm = 0.0;  // the workspace soft limits of the axis
  double v_max = 0.0;                 // |commanded velocity| is clamped to it
  double a_max = 0.0, j_max = 0.0;
  // A jog by distance: the window of the S-curve's sliding average, as a fraction of its
  // duration ([planning] jerk_ramp; 0 leaves the S-curve's jerk steps).
  double jerk_ramp = 0.0;
};

// The rest-to-rest move of a jog by distance: the S-curve from p0 over `distance` at up to
// `velocity`, averaged over a window of width `window` [s] (none: the S-curve itself). The
// average of a profile over a sliding window keeps its velocity, acceleration and jerk within
// the bounds the profile keeps (each is the mean of the profile's own over the window), makes
// the jerk continuous (linear ramps over the window instead of steps) and lasts `window` longer.
struct RestToRest {
  double p0 = 0.0;
  double distance = 0.0;
  SCurve curve;
  double window = 0.0;
  double duration() const { return curve.duration() + window; }
  // The state at time t from the start; from duration() on exactly at rest at p0 + distance.
  AxisState state(double t) const;
};
RestToRest plan_rest_to_rest(double p0, double distance, double velocity, const JogLimits& l);

class JogGenerator {
 public:
  JogGenerator() = default;
  // Starts from rest at `p` (which must lie within the limits), at velocity 0.
  JogGenerator(const JogLimits& limits, double period_s, double p);

  // A new commanded velocity [mm/s], signed; clamped to v_max. 0 = ramp to rest.
  void command(double velocity);
  // Move by `distance` [mm] (signed) at up to |velocity|, from rest only; false (and nothing
  // done) if the end would leave the soft limits or the jog is not at rest. Afterwards command()
  // with a velocity other than 0 changes nothing (the dead-man's refresh), 0 ramps to rest.
  bool move_by(double distance, double velocity);
  // Ramp to rest and stay there (the dead-man, STOP): later commands are ignored.
  void stop();
  // The next cycle's state (the first call gives the state one period after the start).
  AxisState next();

  // Not moving, and not told to: the ramp to v = 0 is over.
  bool at_rest() const {
    return mode_ == Mode::kDistance ? t_ >= move_.duration()
                                    : mode_ != Mode::kMoving && t_ >= ramp_.duration();
  }
  // stop() was called, or the soft limit made the jog stop: it takes no more commands.
  bool stopped() const { return mode_ == Mode::kStopped; }
  // Told to move (a velocity other than 0, or a distance), not ramping to rest.
  bool moving() const { return mode_ == Mode::kMoving || mode_ == Mode::kDistance; }
  // The jog by distance ended where it was told to (at rest at its target).
  bool reached() const { return mode_ == Mode::kDistance && at_rest(); }
  // The jog by distance's move (meaningful after move_by()).
  const RestToRest& move() const { return move_; }
  // The soft limit made the jog stop early.
  bool limited() const { return limited_; }
  AxisState state() const { return state_; }
  // Where a stop from the present state would end, and how long it would take.
  double stop_position() const;
  double stop_time() const;

 private:
  void replan(double v1);

  JogLimits limits_;
  double period_ = 0.001;
  VelocityRamp ramp_;
  RestToRest move_;  // kDistance: the move, ramp_ unused
  double t_ = 0.0;   // time on ramp_ (on move_ in kDistance)
  AxisState state_;
  enum class Mode { kRampToRest, kMoving, kDistance, kStopped };
  Mode mode_ = Mode::kRampToRest;  // at rest until a command comes
  double commanded_ = 0.0;
  bool limited_ = false;
};

}  // namespace gantry::daemon::motion
