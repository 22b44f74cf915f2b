#pragma once
// The record the planner thread hands to the RT loop, one per cycle. Plain, fixed-size and
// trivially copyable, so pushing and popping it is a bounded copy with no allocation.

#include <cstdint>
#include <type_traits>

#include "gantry/protocol/axes.hpp"

namespace gantry::runtime {

// The RT path is sized for the largest machine (protocol/axes.hpp); the planning core handles any
// number of axes. Axes beyond the machine's stay 0.
using daemon::protocol::kMaxAxes;

enum SetpointFlags : std::uint8_t {
  kFirstOfJob = 1,    // the first setpoint of a job (or of a stop ramp)
  kLastOfJob = 2,     // the job (or stop ramp) ends here: the axes are at rest afterwards
  kStopRamp = 4,      // part of a controlled stop, not of the job's own trajectory
  kUnderrunRamp = 8,  // the RT loop's own stop ramp after the ring ran dry (never in the ring)
  kJogSetpoint = 16,  // a jog, computed by the RT loop itself (never in the ring)
  kJogStopping = 32,  // with kJogSetpoint: on the jog's stop ramp (dead-man, STOP, soft limit)
  // With kJogSetpoint: a jog by distance (JOG_DISTANCE), which the job trace records as it does a
  // job (gantryctl identify --excite fits the mode it rings); its last setpoint has kLastOfJob.
  kJogByDistance = 64,
};

struct Setpoint {
  std::uint32_t job_id = 0;
  std::uint32_t index = 0;  // sample number within the job, from 0
  std::uint32_t count = 0;  // samples in the job (or stop ramp)
  std::uint8_t flags = 0;
  double t = 0.0;                      // job time: where on the planned trajectory [s]
  double rate = 1.0;                   // dt/d(real time): the feed (override, hold) in force
  double position[kMaxAxes] = {};      // [mm]
  double velocity[kMaxAxes] = {};      // [mm/s], kept for a controlled stop from this setpoint
  double acceleration[kMaxAxes] = {};  // [mm/s^2]
  double jerk[kMaxAxes] = {};          // [mm/s^3], for logs and checks
};
static_assert(std::is_trivially_copyable_v<Setpoint>);

}  // namespace gantry::runtime
