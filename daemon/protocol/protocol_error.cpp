#include "gantry/protocol/protocol_error.hpp"

namespace gantry::daemon::protocol {

const char* to_string(ProtocolError code) {
  switch (code) {
    case ProtocolError::kOk:
      return "ok";
    case ProtocolError::kUnknownCommand:
      return "unknown_command";
    case ProtocolError::kBadLength:
      return "bad_length";
    case ProtocolError::kBadJobId:
      return "bad_job_id";
    case ProtocolError::kOutOfRange:
      return "out_of_range";
    case ProtocolError::kReservedNotZero:
      return "reserved_not_zero";
    case ProtocolError::kNoJobOpen:
      return "no_job_open";
    case ProtocolError::kOtherJobOpen:
      return "other_job_open";
    case ProtocolError::kPointOutOfOrder:
      return "point_out_of_order";
    case ProtocolError::kDuplicate:
      return "duplicate";
    case ProtocolError::kTooManyPoints:
      return "too_many_points";
    case ProtocolError::kTooFewPoints:
      return "too_few_points";
    case ProtocolError::kMissingPoints:
      return "missing_points";
    case ProtocolError::kBadChecksum:
      return "bad_checksum";
    case ProtocolError::kNotCyclic:
      return "not_cyclic";
    case ProtocolError::kBusJobsDisabled:
      return "bus_jobs_disabled";
    case ProtocolError::kOutsideWorkspace:
      return "outside_workspace";
    case ProtocolError::kAboveMachineLimit:
      return "above_machine_limit";
    case ProtocolError::kBadLimit:
      return "bad_limit";
    case ProtocolError::kWrongAxisCount:
      return "wrong_axis_count";
    case ProtocolError::kNotRepresentable:
      return "not_representable";
    case ProtocolError::kTooManySegments:
      return "too_many_segments";
    case ProtocolError::kJobTooLong:
      return "job_too_long";
    case ProtocolError::kTwoSenders:
      return "two_senders";
    case ProtocolError::kWrongState:
      return "wrong_state";
    case ProtocolError::kQueueFull:
      return "queue_full";
    case ProtocolError::kUnknownJob:
      return "unknown_job";
    case ProtocolError::kNotPlanned:
      return "not_planned";
    case ProtocolError::kNotAllowed:
      return "not_allowed";
    case ProtocolError::kNotHomed:
      return "not_homed";
    case ProtocolError::kPlanInfeasible:
      return "plan_infeasible";
    case ProtocolError::kPlanFailed:
      return "plan_failed";
    case ProtocolError::kNotMoving:
      return "not_moving";
    case ProtocolError::kNotHeld:
      return "not_held";
    case ProtocolError::kNoHeadroom:
      return "no_headroom";
    case ProtocolError::kDrivesMissing:
      return "drives_missing";
    case ProtocolError::kJogNotReleased:
      return "jog_not_released";
    case ProtocolError::kOutsideSoftLimits:
      return "outside_soft_limits";
  }
  return "unknown_error";
}

const char* describe(ProtocolError code) {
  switch (code) {
    case ProtocolError::kOk:
      return "no error";
    case ProtocolError::kUnknownCommand:
      return "byte 0 is not a command of the job protocol";
    case ProtocolError::kBadLength:
      return "the frame has the wrong number of data bytes";
    case ProtocolError::kBadJobId:
      return "job id 0 is reserved";
    case ProtocolError::kOutOfRange:
      return "a field is outside its range";
    case ProtocolError::kReservedNotZero:
      return "a reserved byte or flag bit is not zero";
    case ProtocolError::kNoJobOpen:
      return "no BEGIN for this job";
    case ProtocolError::kOtherJobOpen:
      return "another job is being assembled";
    case ProtocolError::kPointOutOfOrder:
      return "this is not the next point frame expected";
    case ProtocolError::kDuplicate:
      return "this value was already received";
    case ProtocolError::kTooManyPoints:
      return "more points than allowed";
    case ProtocolError::kTooFewPoints:
      return "fewer points than the method needs";
    case ProtocolError::kMissingPoints:
      return "point count at COMMIT does not match";
    case ProtocolError::kBadChecksum:
      return "checksum at COMMIT does not match the frames received";
    case ProtocolError::kNotCyclic:
      return "cycle jerk given for a job that is not cyclic";
    case ProtocolError::kBusJobsDisabled:
      return "jobs, START, RESET and POWER from the bus are turned off (bus_jobs = false)";
    case ProtocolError::kOutsideWorkspace:
      return "a via point lies outside the workspace soft limits";
    case ProtocolError::kAboveMachineLimit:
      return "a job limit exceeds the machine limit";
    case ProtocolError::kBadLimit:
      return "a job limit is not a positive finite value";
    case ProtocolError::kWrongAxisCount:
      return "the job's axis count differs from the machine's";
    case ProtocolError::kNotRepresentable:
      return "the job cannot be carried by the wire format";
    case ProtocolError::kTooManySegments:
      return "repetitions x segments above the configured maximum";
    case ProtocolError::kJobTooLong:
      return "the job would run longer than the configured maximum";
    case ProtocolError::kTwoSenders:
      return "two senders use one job id; the job was dropped";
    case ProtocolError::kWrongState:
      return "not allowed in the current state";
    case ProtocolError::kQueueFull:
      return "the job queue is full";
    case ProtocolError::kUnknownJob:
      return "no such job queued, planned or moving";
    case ProtocolError::kNotPlanned:
      return "the job's plan is not ready";
    case ProtocolError::kNotAllowed:
      return "the configuration does not allow this command from the bus";
    case ProtocolError::kNotHomed:
      return "an axis that must be homed first (require_homing) is not homed";
    case ProtocolError::kPlanInfeasible:
      return "no timing meets the limits";
    case ProtocolError::kPlanFailed:
      return "the planner refused the job";
    case ProtocolError::kNotMoving:
      return "no job moves: nothing to hold";
    case ProtocolError::kNotHeld:
      return "no such job is held";
    case ProtocolError::kNoHeadroom:
      return "retired: a hold is never refused for want of headroom (older gantryd only)";
    case ProtocolError::kDrivesMissing:
      return "a drive is not configured yet (not there, gone or booting): wait for it";
    case ProtocolError::kJogNotReleased:
      return "the last jog was stopped (dead-man, STOP, soft limit, fault): JOG 0 releases it "
             "first";
    case ProtocolError::kOutsideSoftLimits:
      return "the axis stands outside its soft limits (min_mm / max_mm), or at one jogging "
             "outwards, or the end of the JOG_DISTANCE (field 2) would leave them: refused, not "
             "shortened";
  }
  return "unknown error code";
}

}  // namespace gantry::daemon::protocol
