#pragma once
// The job trace on the local control socket (docs/trace.md): what the RT loop commanded in every
// cycle of the last job and what the drives answered, as gantryctl trace fetches it. The client
// sends a kTraceRequest message (no payload); the daemon answers kTraceHeader, then kTraceRows
// chunks, then kTraceEnd (or kError, and closes, when a new job replaced the trace meanwhile).
// Every number is little-endian; doubles are IEEE 754 binary64, so the client gets the very
// values the loop commanded. Pure: rows in, bytes out and back.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gantry/protocol/axes.hpp"
#include "gantry/result.hpp"

namespace gantry::daemon::protocol {

// 2: rows carry the loop's wake-up time (time_us).
inline constexpr std::uint8_t kTraceFormat = 2;

// One cycle that went to the drives (or was due to: `sent` false during a bus-off).
struct TraceRow {
  std::uint32_t job_id = 0;
  std::uint32_t index = 0;  // the setpoint's sample number within its job or stop ramp
  std::uint8_t flags = 0;   // the setpoint's flags (runtime/setpoint.hpp SetpointFlags)
  bool from_ring = false;   // a setpoint of the stream (else held, or the loop's own ramp)
  bool enabled = false;     // every drive in operation enabled
  bool sent = false;        // RPDOs and SYNC went out
  bool moving = false;      // a job, a stop ramp or the loop's ramp moved the axes
  std::uint64_t sync = 0;   // the loop's count of cycles that went out
  // When the RT loop woke for this cycle, in us after it woke for the job's first setpoint
  // (CLOCK_MONOTONIC): unlike sync x period, it counts the periods a late loop missed.
  std::int64_t time_us = 0;
  // Per axis, commanded: position [mm], velocity, acceleration, jerk; the target [counts].
  std::array<double, kMaxAxes> p{}, v{}, a{}, j{};
  std::array<std::int32_t, kMaxAxes> target{};
  // The drive's position actual value [counts] at the SYNC after the one that carried this
  // setpoint (where the axis got to with it), when its TPDO came; actual_valid says which did.
  std::array<std::int32_t, kMaxAxes> actual{};
  std::array<bool, kMaxAxes> actual_valid{};
  bool operator==(const TraceRow&) const = default;
};

// An axis's name and scale: counts = sign * mm * counts_per_mm + offset_counts.
struct TraceAxis {
  std::string name;
  double counts_per_mm = 1.0;
  int sign = 1;
  std::int32_t offset_counts = 0;
  double to_mm(std::int32_t counts) const {
    return (static_cast<double>(counts) - offset_counts) / (sign * counts_per_mm);
  }
  bool operator==(const TraceAxis&) const = default;
};

struct TraceHeader {
  std::uint32_t period_us = 1000;
  std::uint32_t job_id = 0;    // 0: no job ran since the start
  std::uint32_t rows = 0;      // rows that follow
  std::uint32_t capacity = 0;  // [trace] cycles
  // Cycles of the job that were not kept because the trace was full, and records the RT loop
  // could not hand over (its queue to the housekeeping thread was full).
  std::uint32_t dropped = 0;
  std::uint32_t lost = 0;
  bool complete = false;  // the job and its settling cycles are over (else it is still running)
  std::vector<TraceAxis> axes;
  bool operator==(const TraceHeader&) const = default;
};

// Bytes per row for `axes` axes.
std::size_t trace_row_bytes(int axes);

std::vector<std::uint8_t> encode_trace_header(const TraceHeader& h);
// Rows [first, first + rows.size()) of a trace with `axes` axes.
std::vector<std::uint8_t> encode_trace_rows(std::uint32_t first, std::span<const TraceRow> rows,
                                            int axes);
std::vector<std::uint8_t> encode_trace_end(std::uint32_t rows);

// Decoders: kBadInput, with what is wrong, for a payload that is not what it says.
Result<TraceHeader> decode_trace_header(std::span<const std::uint8_t> payload);
// Appends the chunk's rows to `out`; `first` must be out->size(). On an error `out` is unchanged.
Status decode_trace_rows(std::span<const std::uint8_t> payload, int axes,
                         std::vector<TraceRow>* out);
std::optional<std::uint32_t> decode_trace_end(std::span<const std::uint8_t> payload);

}  // namespace gantry::daemon::protocol
