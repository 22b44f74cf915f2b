#pragma once
// What one job may cost. A job's plan holds every segment of every repetition (a cyclic job is
// laid out in full), so repetitions x segments decides the memory a job takes, and its duration
// decides how long the machine is committed to it and whether its setpoint index and elapsed
// time fit their fields. Both are capped before anything is planned, for jobs from the bus, from
// job files (gantryd --job) and in `gantryctl plan` alike (docs/configuration.md, [protocol]).

#include <cstdint>
#include <optional>
#include <string>

#include "gantry/planner.hpp"
#include "gantry/protocol/protocol_error.hpp"

namespace gantry::daemon::protocol {

struct JobCaps {
  int max_points = 1000;           // via points of one job (max_job_points)
  long max_segments = 100'000;     // repetitions x (via points - 1) (max_job_segments)
  double max_duration_s = 86'400;  // planned duration (max_job_duration_s)
};

struct CapViolation {
  ProtocolError code = ProtocolError::kOk;  // kTooManyPoints, kTooManySegments or kJobTooLong
  // The context for the REJECTED index field: the largest point count (kTooManyPoints), or the
  // most repetitions of this job's cycle that the cap allows (clamped to 0..65535).
  std::uint16_t index = 0;
  std::string message;
};

// Segments of the job as given: repetitions x (via points - 1), at least 0.
long job_segments(long via_points, long repetitions);

// A lower bound of the job's duration [s]: every segment takes at least as long as its slowest
// axis needs at that axis's velocity limit, whatever the timing. 0 when the limits are unusable
// (they are checked elsewhere).
double shortest_duration(const PlanRequest& request);

// The first cap the job exceeds, checked from its size alone: via points, segments, the lower
// bound of its duration.
std::optional<CapViolation> check_job_caps(const PlanRequest& request, const JobCaps& caps);
// The same before any via point is known (BEGIN): points and segments only.
std::optional<CapViolation> check_job_caps(long via_points, long repetitions, const JobCaps& caps);

// The planned duration against the cap: what the lower bound at COMMIT could not rule out.
std::optional<CapViolation> check_planned_duration(double duration_s, const JobCaps& caps);

}  // namespace gantry::daemon::protocol
