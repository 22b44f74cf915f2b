#pragma once
// What the machine allows every job: the workspace soft limits and the kinematic ceilings. A job
// is checked against it before anything is planned, whether it came over the bus or from a file.

#include <optional>
#include <string>
#include <vector>

#include "gantry/job_file.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/job_caps.hpp"
#include "gantry/protocol/protocol_error.hpp"

namespace gantry::daemon::protocol {

struct MachineEnvelope {
  std::vector<double> workspace_min;  // [mm] per axis
  std::vector<double> workspace_max;  // [mm] per axis
  Limits limits;                      // machine limits per axis (asymmetric allowed)
  JobCaps caps;                       // what one job may cost (points, segments, duration)
  int axes() const { return static_cast<int>(workspace_min.size()); }
};

struct JobViolation {
  ProtocolError code = ProtocolError::kOk;
  int axis = -1;      // -1: not axis-specific
  int point = -1;     // via point row for kOutsideWorkspace
  int quantity = -1;  // 0 velocity, 1 acceleration, 2 jerk for limit errors
  int index = -1;     // the REJECTED index of a cap (protocol/job_caps.hpp)
  std::string message;
};

// Where a REJECTED reply for the violation points: field = the axis (FF: none), index = the via
// point (outside_workspace), the quantity (limits) or the cap's context.
std::uint8_t rejection_field(const JobViolation& v);
std::uint16_t rejection_index(const JobViolation& v);

// Checks via points against the workspace, the job's limits against the machine limits (every
// job limit interval must lie inside the machine's) and the job's size against the caps.
// Returns the first violation found.
std::optional<JobViolation> check_job(const PlanRequest& request, const MachineEnvelope& machine);

// The request of a job file as the machine runs it: a job without limits gets the machine limits.
PlanRequest request_for_machine(const Job& job, const MachineEnvelope& machine);
// check_job on request_for_machine(job, machine): the same check as for jobs from the bus.
std::optional<JobViolation> check_job(const Job& job, const MachineEnvelope& machine);

}  // namespace gantry::daemon::protocol
