#pragma once
// The job trace (docs/trace.md): per cycle of the job running or, once it is over, of the last
// one, what the RT loop commanded (p, v, a, j and the target of every axis) and where each drive
// got to with it (its position actual value at the next SYNC, from its TPDO1). Filled by the
// housekeeping thread from the records the RT loop pushes into a lock-free queue
// (CycleLoop::set_job_trace); its rows are allocated once, at construction, and a job longer
// than them keeps its first `capacity` cycles and counts the rest. Read by the control socket
// (gantryctl trace). No threads, no clocks: records in, rows out.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "gantry/protocol/trace_message.hpp"
#include "gantry/runtime/cycle_loop.hpp"

namespace gantry::runtime {

using daemon::protocol::TraceRow;

struct TraceStoreOptions {
  std::size_t capacity = 30'000;  // rows ([trace] cycles)
  int axes = 3;
  // Cycles kept after the job's last setpoint (or its stop ramp's): the drives settle. The last
  // rows' actual positions come in up to two cycles after the trace ended.
  std::size_t settle_cycles = 50;
};

class TraceStore {
 public:
  explicit TraceStore(const TraceStoreOptions& options);

  // One record of the RT loop, in the order it pushed them. The first setpoint of a job (not of
  // a stop ramp) starts a new trace.
  void add(const SentSetpoint& record);
  // Drains the loop's queue into the store; `lost` is the queue's count of records it could not
  // take (full), for the header.
  void drain(SetpointTrace& queue);

  std::span<const TraceRow> rows() const { return {rows_.data(), rows_.size()}; }
  std::size_t capacity() const { return options_.capacity; }
  std::uint32_t job_id() const { return job_id_; }
  // Cycles of this job not kept because the store was full.
  std::uint64_t dropped() const { return dropped_; }
  // Records missing between two kept ones (the loop's queue was full): a gap in `sync`.
  std::uint64_t lost() const { return lost_; }
  bool recording() const { return recording_; }
  // Bumped by every new trace: a reader that sees it change knows its rows were replaced.
  std::uint64_t generation() const { return generation_; }

 private:
  void take_actuals(const SentSetpoint& record);

  TraceStoreOptions options_;
  std::vector<TraceRow> rows_;  // capacity reserved once
  std::uint32_t job_id_ = 0;
  std::uint64_t dropped_ = 0, lost_ = 0, generation_ = 0;
  std::uint64_t last_sync_ = 0;
  std::int64_t start_ns_ = 0;  // the loop's wake-up for the job's first setpoint
  bool recording_ = false;
  std::size_t settle_left_ = 0;
};

}  // namespace gantry::runtime
