#pragma once
// The job assembler: the frames of one job in (BEGIN, POINT, LIMIT, CYCLE_JERK, COMMIT, already
// decoded), a complete, checked job out on COMMIT. One job at a time: the job id in every frame
// is how a second sender's interleaved frames are told apart and refused. A refused frame
// changes nothing, so the sender can correct it and go on; BEGIN with the same id starts over,
// ABORT / RESET drop the partial job. After such a restart, a frame that only the sequence cut
// off can explain proves a second sender with the same id: the job is dropped (two_senders,
// docs/job-protocol.md "Two senders, one id").

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "gantry/protocol/bus_job.hpp"
#include "gantry/protocol/checksum.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/protocol/reply.hpp"

namespace gantry::daemon::protocol {

struct AssemblerSettings {
  // Limits a job leaves out are taken from here; its caps (max_job_points, ...) bound BEGIN.
  MachineEnvelope machine;
  // The point-to-point construction's jerk-ramp width of every job assembled ([planning]
  // jerk_ramp): the wire format has no field for it.
  double jerk_ramp = PlanOptions{}.jerk_ramp;
  // The machine's structural modes ([axes.<name>] modes) and the residual allowed of them: every
  // job of one cycle is timed against them (a cyclic job's cycles never rest, so it is not).
  std::vector<VibrationMode> suppress_modes;
  double residual_tolerance = PlanOptions{}.residual_tolerance;
  // Windowed planning ([planning] windowed) and the evaluation budget of a short job's windowed
  // search ([planning] windowed_budget).
  PlanOptions::Windowing windowing = PlanOptions{}.windowing;
  int windowed_budget = PlanOptions{}.max_windowed_refine_evaluations;
};

struct AssemblyStep {
  std::optional<Reply> reply;  // Accepted for BEGIN, Rejected for any refused frame
  std::optional<BusJob> job;   // set when COMMIT completed a valid job (no reply yet: the
                               // state machine answers, since it decides about the queue)
};

class JobAssembler {
 public:
  explicit JobAssembler(AssemblerSettings settings);

  // `c` must be a job frame (is_job_frame); anything else is refused as an unknown command.
  AssemblyStep accept(const Command& c);

  bool open() const { return begin_.has_value(); }
  std::uint8_t job() const { return begin_ ? begin_->job : 0; }
  void abort();
  const AssemblerSettings& settings() const { return settings_; }
  // The machine's axis count (settings().machine.axes(); kGantryAxes when it gives none).
  int axes() const { return axes_; }

 private:
  AssemblyStep on_begin(const Begin& b);
  AssemblyStep on_point(const Point& p);
  AssemblyStep on_limit(const Limit& l);
  AssemblyStep on_cycle_jerk(const CycleJerk& c);
  AssemblyStep on_commit(const Commit& c);
  std::optional<Rejection> check_open(const Command& c, std::uint8_t job) const;
  void take(const Command& c);
  AssemblyStep two_senders(const Command& c, std::uint8_t job, std::uint16_t index);

  // Where the sequence that a BEGIN of the same id started over stood: the slot it expected
  // next (0: none to tell apart) and, if it was complete, its checksum.
  struct CutOff {
    std::size_t next = 0;
    std::optional<std::uint16_t> checksum;
  };

  AssemblerSettings settings_;
  std::optional<Begin> begin_;
  int axes_ = kGantryAxes;  // the machine's (settings_.machine.axes())
  std::size_t next_ = 0;    // point * axes_ + axis of the next POINT expected
  std::vector<std::int32_t> positions_;
  std::array<std::array<std::uint32_t, 3>, kMaxAxes> limits_{};  // 0 = not given
  std::array<std::optional<std::int32_t>, kMaxAxes> cycle_jerk_{};
  JobChecksum checksum_;
  std::optional<CutOff> cut_off_;  // set while the job runs after a restart
};

}  // namespace gantry::daemon::protocol
