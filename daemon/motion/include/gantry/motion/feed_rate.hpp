#pragma once
// Feed override and hold (PLCopen MC_SetOverride, MC_Halt and continue): the planned trajectory
// p(tau) is sampled on a warped time base tau(t) whose rate r = dtau/dt follows the commanded
// override on a jerk-limited ramp (r, r' and r'' bounded). The drive then sees
//   v = p' r,   a = p'' r^2 + p' r',   j = p''' r^3 + 3 p'' r r' + p' r''
// and the bounds on r, r', r'' below, taken from the plan's per-axis peaks |p'|, |p''|, |p'''| and
// the machine limits, keep v, a and j within the machine limits during and after every change
// (the proof: docs/math.md, "Feed override"). The path never changes, only the pace along it.
// Pure, closed form and fixed-size: the planner thread evaluates it once per setpoint.

#include <array>
#include <cstdint>
#include <span>

#include "gantry/planner.hpp"
#include "gantry/protocol/axes.hpp"

namespace gantry::daemon::motion {

inline constexpr double kMaxOverride = 1.5;  // 150 %
// Ramps run only below this fraction of the largest steady rate (FeedEnvelope::steady_rate):
// what is left over is the headroom r' and r'' are paid from, so every ramp takes a bounded time.
inline constexpr double kFeedReserve = 0.95;

// What limits the rate: the quantity and the axis whose machine limit the plan's peak would
// reach first as the rate grows.
enum class FeedBound : std::uint8_t { kNone = 0, kVelocity = 1, kAcceleration = 2, kJerk = 3 };
const char* to_string(FeedBound b);

struct FeedEnvelope {
  int axes = 0;
  // Per axis: the plan's peaks |p'|, |p''|, |p'''| and the machine's symmetric limits.
  std::array<double, protocol::kMaxAxes> peak_v{}, peak_a{}, peak_j{};
  std::array<double, protocol::kMaxAxes> limit_v{}, limit_a{}, limit_j{};
  // The largest constant rate at which every axis stays within the machine limits (>= 1 for a
  // plan within them), capped at kMaxOverride / kFeedReserve.
  double steady_rate = 1.0;
  // The highest rate a ramp may reach: min(kMaxOverride, kFeedReserve x steady_rate), rounded
  // down to whole percent.
  double max_rate = kMaxOverride;
  int axis = 0;  // the axis and quantity that set steady_rate
  FeedBound bound = FeedBound::kNone;

  // Whether ramps may start from rate 1 (100 %): the plan leaves headroom at its own pace. A plan
  // that uses the machine limits to the full keeps 100 % under any override; a hold then ramps
  // where the path ahead leaves local headroom (local_headroom.hpp).
  bool adjustable() const { return max_rate >= 1.0; }
  // The highest rate at or below `rate` that a ramp may reach (0..max_rate).
  double clamp(double rate) const;
};

// From the plan's per-axis peaks (one entry per axis, at most protocol::kMaxAxes) and the machine's
// limits (at least as many axes).
FeedEnvelope feed_envelope(std::span<const double> peak_v, std::span<const double> peak_a,
                           std::span<const double> peak_j, const Limits& machine);

// |r'| <= d1, |r''| <= d2 for a ramp whose rate stays within [0, top_rate]; both 0 when
// top_rate leaves no headroom (above max_rate).
struct RampBounds {
  double d1 = 0.0;
  double d2 = 0.0;
};
RampBounds ramp_bounds(const FeedEnvelope& e, double top_rate);
// The same bounds without the max_rate check (no reserve): what the peaks leave at top_rate, both
// 0 when a peak is at its limit there. For envelopes of a stretch of path (local_headroom.hpp).
RampBounds headroom_bounds(const FeedEnvelope& e, double top_rate);

// A closed range of values.
struct Interval {
  double lo = 0.0, hi = 0.0;
};

// The warped time base at one instant: tau and its first three derivatives in t.
struct FeedState {
  double tau = 0.0;
  double r = 1.0;
  double dr = 0.0;
  double ddr = 0.0;
};

// tau(t) from t = 0: phases of constant r'' (a brake of r' when a change comes while a ramp is
// under way, then the three phases of a jerk-limited S-ramp of r), then the target rate for
// ever. Fixed-size: making or evaluating one never allocates.
class FeedProfile {
 public:
  // tau = tau0 + rate t.
  static FeedProfile constant(double tau0, double rate);
  // From `from` (r'' ignored) to `target` with the envelope's bounds. The brake, when r' != 0,
  // uses `brake_d2` (the r'' bound of the ramp under way: braking stays within that ramp's
  // rates). false when the envelope leaves no headroom for the ramp (the caller keeps the old
  // profile).
  static bool change(const FeedState& from, double target, const FeedEnvelope& e, double brake_d2,
                     FeedProfile& out);

  // At `from` (r' must be 0), the rate in force for `wait` seconds, then the S-ramp to `target`
  // with the bounds `b` (the caller's: e.g. the local headroom of the stretch of path the ramp
  // covers). false when r' != 0 or the bounds are not positive.
  static bool ramp_after(const FeedState& from, double wait, double target, const RampBounds& b,
                         FeedProfile& out);

  FeedState at(double t) const;
  double duration() const { return end_; }  // when the ramp is over (0 for a constant rate)
  double target() const { return target_; }
  // The r'' bound the phase in force at t follows (0 for a constant rate): what a change at t
  // brakes r' with.
  double bound_at(double t) const { return phases_[phase_at(t)].bound; }
  // The range of r'' over [t0, t1]: the hull of the constant r'' of every phase in force there.
  Interval ddr_range(double t0, double t1) const;
  // The r' bound of the ramp (no |r'| in it is larger; 0 for a constant rate).
  double bound_d1() const { return d1_; }

 private:
  struct Phase {
    double t0 = 0.0;     // start time
    FeedState start;     // tau, r, r' at t0; ddr = this phase's constant r''
    double bound = 0.0;  // the r'' bound of the ramp this phase belongs to
  };
  int phase_at(double t) const;
  void push(FeedState& s, double& t, double ddr, double dt, double bound);
  void push_s_ramp(FeedState& s, double& t, double target, const RampBounds& b);
  std::array<Phase, 5> phases_{};
  int count_ = 0;
  double end_ = 0.0;
  double target_ = 1.0;
  double d1_ = 0.0;
};

// The rate a job starts at (from rest: no ramp) under the override `commanded`, for a plan whose
// ramps may reach `max_rate`: the override, clamped, except that a plan without headroom at its
// own pace (max_rate < 1) runs at 1 when the override asks for 100 % or more, and one with
// max_rate 0 (no headroom known) always does.
double start_rate(double commanded, double max_rate);

// How long a ramp from rest in r' (from_rate) to `target` takes with `b`: 0 for no change,
// infinite without headroom.
double ramp_time(double from_rate, double target, const RampBounds& b);

}  // namespace gantry::daemon::motion
