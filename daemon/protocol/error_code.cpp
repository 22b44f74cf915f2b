#include "protocol/error_code.hpp"

namespace gantry::daemon::protocol {

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kOk:
      return "ok";
    case ErrorCode::kUnknownCommand:
      return "unknown_command";
    case ErrorCode::kBadLength:
      return "bad_length";
    case ErrorCode::kBadJobId:
      return "bad_job_id";
    case ErrorCode::kOutOfRange:
      return "out_of_range";
    case ErrorCode::kReservedNotZero:
      return "reserved_not_zero";
    case ErrorCode::kNoJobOpen:
      return "no_job_open";
    case ErrorCode::kOtherJobOpen:
      return "other_job_open";
    case ErrorCode::kPointOutOfOrder:
      return "point_out_of_order";
    case ErrorCode::kDuplicate:
      return "duplicate";
    case ErrorCode::kTooManyPoints:
      return "too_many_points";
    case ErrorCode::kTooFewPoints:
      return "too_few_points";
    case ErrorCode::kMissingPoints:
      return "missing_points";
    case ErrorCode::kBadChecksum:
      return "bad_checksum";
    case ErrorCode::kNotCyclic:
      return "not_cyclic";
    case ErrorCode::kBusJobsDisabled:
      return "bus_jobs_disabled";
    case ErrorCode::kOutsideWorkspace:
      return "outside_workspace";
    case ErrorCode::kAboveMachineLimit:
      return "above_machine_limit";
    case ErrorCode::kBadLimit:
      return "bad_limit";
    case ErrorCode::kWrongAxisCount:
      return "wrong_axis_count";
    case ErrorCode::kNotRepresentable:
      return "not_representable";
    case ErrorCode::kTooManySegments:
      return "too_many_segments";
    case ErrorCode::kJobTooLong:
      return "job_too_long";
    case ErrorCode::kTwoSenders:
      return "two_senders";
    case ErrorCode::kWrongState:
      return "wrong_state";
    case ErrorCode::kQueueFull:
      return "queue_full";
    case ErrorCode::kUnknownJob:
      return "unknown_job";
    case ErrorCode::kNotPlanned:
      return "not_planned";
    case ErrorCode::kNotAllowed:
      return "not_allowed";
    case ErrorCode::kPlanInfeasible:
      return "plan_infeasible";
    case ErrorCode::kPlanFailed:
      return "plan_failed";
  }
  return "unknown_error";
}

const char* describe(ErrorCode code) {
  switch (code) {
    case ErrorCode::kOk:
      return "no error";
    case ErrorCode::kUnknownCommand:
      return "byte 0 is not a command of the job protocol";
    case ErrorCode::kBadLength:
      return "the frame has the wrong number of data bytes";
    case ErrorCode::kBadJobId:
      return "job id 0 is reserved";
    case ErrorCode::kOutOfRange:
      return "a field is outside its range";
    case ErrorCode::kReservedNotZero:
      return "a reserved byte or flag bit is not zero";
    case ErrorCode::kNoJobOpen:
      return "no BEGIN for this job";
    case ErrorCode::kOtherJobOpen:
      return "another job is being assembled";
    case ErrorCode::kPointOutOfOrder:
      return "this is not the next point frame expected";
    case ErrorCode::kDuplicate:
      return "this value was already received";
    case ErrorCode::kTooManyPoints:
      return "more points than allowed";
    case ErrorCode::kTooFewPoints:
      return "fewer points than the method needs";
    case ErrorCode::kMissingPoints:
      return "point count at COMMIT does not match";
    case ErrorCode::kBadChecksum:
      return "checksum at COMMIT does not match the frames received";
    case ErrorCode::kNotCyclic:
      return "cycle jerk given for a job that is not cyclic";
    case ErrorCode::kBusJobsDisabled:
      return "jobs, START, RESET and POWER from the bus are turned off (bus_jobs = false)";
    case ErrorCode::kOutsideWorkspace:
      return "a via point lies outside the workspace soft limits";
    case ErrorCode::kAboveMachineLimit:
      return "a job limit exceeds the machine limit";
    case ErrorCode::kBadLimit:
      return "a job limit is not a positive finite value";
    case ErrorCode::kWrongAxisCount:
      return "the job's axis count differs from the machine's";
    case ErrorCode::kNotRepresentable:
      return "the job cannot be carried by the wire format";
    case ErrorCode::kTooManySegments:
      return "repetitions x segments above the configured maximum";
    case ErrorCode::kJobTooLong:
      return "the job would run longer than the configured maximum";
    case ErrorCode::kTwoSenders:
      return "two senders use one job id; the job was dropped";
    case ErrorCode::kWrongState:
      return "not allowed in the current state";
    case ErrorCode::kQueueFull:
      return "the job queue is full";
    case ErrorCode::kUnknownJob:
      return "no such job queued, planned or moving";
    case ErrorCode::kNotPlanned:
      return "the job's plan is not ready";
    case ErrorCode::kNotAllowed:
      return "the configuration does not allow this command from the bus";
    case ErrorCode::kPlanInfeasible:
      return "no timing meets the limits";
    case ErrorCode::kPlanFailed:
      return "the planner refused the job";
  }
  return "unknown error code";
}

}  // namespace gantry::daemon::protocol
