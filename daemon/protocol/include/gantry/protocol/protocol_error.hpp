#pragma once
// Error codes of the job protocol (ProtocolError: named apart from the core's gantry::ErrorCode),
// as they travel in byte 3 of a REJECTED reply and byte 2 of a PLAN_RESULT reply. The numbers are
// part of the wire format (docs/job-protocol.md): never renumber.

#include <cstdint>

namespace gantry::daemon::protocol {

enum class ProtocolError : std::uint8_t {
  kOk = 0,
  // Frame-level: found by the decoder from one frame alone.
  kUnknownCommand = 1,   // byte 0 is no command of the protocol
  kBadLength = 2,        // the frame has the wrong number of data bytes (index = length received)
  kBadJobId = 3,         // job id 0 where a job is named (0 is reserved for "no job" / "any job")
  kOutOfRange = 4,       // a field is outside its documented range (field = its byte offset)
  kReservedNotZero = 5,  // a reserved byte or flag bit is set
  // Job assembly: found by the assembler from the sequence of frames.
  kNoJobOpen = 10,        // POINT / LIMIT / CYCLE_JERK / COMMIT without a BEGIN
  kOtherJobOpen = 11,     // the frame names a job other than the one being assembled
  kPointOutOfOrder = 12,  // not the next (point, axis) expected (index = the point expected)
  kDuplicate = 13,        // this (point, axis), limit or cycle jerk was already received
  kTooManyPoints = 14,    // BEGIN announces more points than max_job_points, or index >= count
  kTooFewPoints = 15,     // BEGIN announces fewer points than the method needs
  kMissingPoints = 16,    // COMMIT before every point arrived, or COMMIT's count differs
  kBadChecksum = 17,      // COMMIT's checksum differs from the sum of the job's frames
  kNotCyclic = 18,        // CYCLE_JERK for a job with repetitions = 1
  kBusJobsDisabled = 19,  // bus_jobs = false: no jobs, START, RESET or POWER from the bus
  // Validation against the machine (also used for job files).
  kOutsideWorkspace = 20,   // a via point is outside the soft limits (field = axis, index = point)
  kAboveMachineLimit = 21,  // a job limit exceeds the machine limit (index = axis)
  kBadLimit = 22,           // a job limit is not positive / finite
  kWrongAxisCount = 23,     // the job does not have one column per configured axis
  kNotRepresentable = 24,   // the job holds something the wire format cannot carry
  // What one job may cost (protocol/job_caps.hpp), also used for job files.
  kTooManySegments = 25,  // repetitions x (points - 1) above max_job_segments
  kJobTooLong = 26,  // the job cannot take less than max_job_duration_s (or its plan takes more)
  // Job assembly again: found from the sequence of frames.
  kTwoSenders = 27,  // a frame continues the job that a BEGIN of the same id started over
  // State machine.
  kWrongState = 30,  // the command is not allowed in the current state (index = state)
  kQueueFull = 31,   // the bounded job queue is full
  kUnknownJob = 32,  // START / STOP / ABORT names a job that is not queued, planned or moving
  kNotPlanned = 33,  // START for a job whose plan is not ready yet
  // Access (docs/security.md).
  kNotAllowed = 34,  // the configuration does not allow this command from the bus
  // Homing.
  kNotHomed = 35,  // a job while an axis with require_homing is not homed (index = unhomed mask)
  // Planning (PLAN_RESULT).
  kPlanInfeasible = 40,  // no timing meets the limits
  kPlanFailed = 41,      // the planner refused the job for another reason (see the daemon log)
  // Feed override and hold (docs/job-protocol.md, "Feed override, hold and resume").
  kNotMoving = 45,  // HOLD while no job moves (index = state)
  kNotHeld = 46,    // RESUME while no job is held, or of a job that is not the held one
  // Retired, never sent: was the refusal of a HOLD at 100 % on a plan at the machine limits,
  // which is now held with the local headroom of its path (motion/local_headroom.hpp). Kept so
  // that old logs and the DBC still decode it.
  kNoHeadroom = 47,
  // Jog (docs/jog.md).
  // JOG after a jog that did not end by JOG 0 (dead-man, STOP, ABORT, soft limit, fault), before
  // a JOG 0 released it (index = the JogEnd of that jog)
  kJogNotReleased = 48,
  // JOG of an axis that stands outside its soft limits (field 1), JOG_DISTANCE whose end would
  // leave them (field 2); index = the axis
  kOutsideSoftLimits = 49,
  // Drives that come up late (docs/operations.md).
  kDrivesMissing = 50,  // POWER, START or HOME while a drive is not configured (index = axis mask)
};

// Short stable name ("bad_checksum") and one sentence for people.
const char* to_string(ProtocolError code);
const char* describe(ProtocolError code);

}  // namespace gantry::daemon::protocol
