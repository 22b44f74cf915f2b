#pragma once
// The only state shared between the RT loop and the other threads, all of it atomics: the RT
// thread publishes counters and the commanded state, the other threads post requests as
// sequence numbers that the loop compares with the last one it served. No locks, no waiting.

#include <atomic>
#include <cstdint>

#include "gantry/runtime/setpoint.hpp"

namespace gantry::runtime {

// The commanded state of every axis, written by the RT thread, read consistently by others
// (a sequence lock whose fields are atomics, so readers never see a torn state).
class CommandedState {
 public:
  struct Snapshot {
    double position[kMaxAxes] = {};
    double velocity[kMaxAxes] = {};
    double acceleration[kMaxAxes] = {};
    std::uint32_t job_id = 0;
    std::uint32_t index = 0;  // real cycles since the job's first setpoint
    double t = 0.0;           // job time of that setpoint (on the warped time base of a feed)
  };
  void publish(const Snapshot& s) {  // RT thread only
    const auto seq = seq_.load(std::memory_order_relaxed);
    seq_.store(seq + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    for (int a = 0; a < kMaxAxes; ++a) {
      p_[a].store(s.position[a], std::memory_order_relaxed);
      v_[a].store(s.velocity[a], std::memory_order_relaxed);
      acc_[a].store(s.acceleration[a], std::memory_order_relaxed);
    }
    job_.store(s.job_id, std::memory_order_relaxed);
    index_.store(s.index, std::memory_order_relaxed);
    t_.store(s.t, std::memory_order_relaxed);
    seq_.store(seq + 2, std::memory_order_release);
  }
  Snapshot read() const {
    Snapshot s;
    for (;;) {
      const auto before = seq_.load(std::memory_order_acquire);
      if (before & 1) continue;
      for (int a = 0; a < kMaxAxes; ++a) {
        s.position[a] = p_[a].load(std::memory_order_relaxed);
        s.velocity[a] = v_[a].load(std::memory_order_relaxed);
        s.acceleration[a] = acc_[a].load(std::memory_order_relaxed);
      }
      s.job_id = job_.load(std::memory_order_relaxed);
      s.index = index_.load(std::memory_order_relaxed);
      s.t = t_.load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == before) return s;
    }
  }

 private:
  std::atomic<std::uint64_t> seq_{0};
  std::atomic<double> p_[kMaxAxes], v_[kMaxAxes], acc_[kMaxAxes], t_{0.0};
  std::atomic<std::uint32_t> job_{0}, index_{0};
};

// A request from a normal thread to the RT loop: bump `posted`; the loop serves it when it sees
// a value it has not served yet.
struct Request {
  std::atomic<std::uint32_t> posted{0};
  void post() { posted.fetch_add(1, std::memory_order_release); }
};

// Faults the RT loop raises by its own supervision, not the CANopen master's events.
enum class LoopFault : std::uint32_t {
  kBusErrorPassive = 1,  // the CAN controller error passive longer than the bound; code = ms
  // The ring ran dry while a job moved (the loop stops on its own ramp); code = empty cycles,
  // detail 0 = the loop's jerk-limited ramp, 1 = the drives' quick stop (no ramp fit the limits).
  kSetpointUnderrun = 2,
  // The loop ran late: code = consecutive late cycles (detail 0) or the wake-up's lateness in us
  // (detail 1).
  kCycleOverrun = 3,
  // A drive's actual position, right before or at its enable, is farther from the last one known
  // than the axis can have moved; node set, code = detail = the distance in um.
  kImplausiblePosition = 4,
  // The two drives of a dual-drive axis are farther apart than its skew window: node = the
  // first drive, code = the skew in um, detail = first node << 24 | second node << 16 | the
  // skew in um up to 65535 (the FAULT frame's detail).
  kSkew = 5,
};

// Where the latched fault came from: fault_kind is a canopen::EventKind or a LoopFault.
enum class FaultSource : std::uint32_t { kCanopen = 0, kLoop = 1 };

struct RtShared {
  // Published by the RT thread.
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> underruns{0};   // cycles the ring was empty during a move
  std::atomic<std::uint64_t> discarded{0};   // setpoints dropped after an underrun ended the job
  std::atomic<std::uint64_t> overruns{0};    // late wake-ups (missed periods)
  std::atomic<std::uint64_t> tx_dropped{0};  // frames the bus layer could not send
  std::atomic<bool> booted{false};           // every drive configured and started
  std::atomic<bool> boot_failed{false};
  // Bit d = drive d is not configured (booting, not there yet, gone, rebooted) and no RESET is
  // needed to boot it (lost drives are not counted): POWER waits for 0 (docs/operations.md,
  // "Drives that come up late").
  std::atomic<std::uint32_t> drives_missing{0};
  std::atomic<bool> enabled{false};  // every drive in operation enabled
  std::atomic<bool> moving{false};   // a job's setpoints are being streamed
  std::atomic<bool> fault{false};    // a drive fault / loss is active
  std::atomic<std::uint32_t> fault_node{0};
  std::atomic<std::uint32_t> fault_source{0};  // FaultSource
  std::atomic<std::uint32_t> fault_kind{0};    // canopen::EventKind or LoopFault of the first fault
  std::atomic<std::uint32_t> fault_code{0};
  // What the FAULT frame carries as detail: for a drive's own fault (drive fault, following
  // error) the EMCY error code it sent (0 if none came), else fault_code.
  std::atomic<std::uint32_t> fault_detail{0};
  std::atomic<std::uint32_t> faults_cleared{0};  // clear_fault requests served
  std::atomic<std::uint32_t> finished_job{0};    // id of the last job whose last setpoint went out
  std::atomic<std::uint32_t> finished_count{0};  // jobs and stop ramps whose last setpoint went out
  // Of the last one finished: its last setpoint's index (its duration in cycles, a job buffered
  // behind it may be moving by the time this is read) and its flags (kStopRamp).
  std::atomic<std::uint32_t> finished_index{0};
  std::atomic<std::uint32_t> finished_flags{0};
  std::atomic<std::uint32_t> started_job{0};
  std::atomic<std::int64_t> job_start_ns{0};   // RT time of the first setpoint of started_job
  std::atomic<std::uint32_t> jobs_started{0};  // first setpoints of jobs sent (stop ramps not)
  CommandedState commanded;

  // More of the CANopen socket's counters (can::BusCounters), totals since start, like
  // tx_dropped.
  std::atomic<std::uint64_t> tx_queued{0};    // frames that waited in its user-space TX queue
  std::atomic<std::uint64_t> tx_enobufs{0};   // refusals by a full interface queue (ENOBUFS)
  std::atomic<std::uint64_t> rx_overflow{0};  // frames lost before the loop read them
  std::atomic<std::uint64_t> master_events_dropped{0};  // the master's event queue was full

  // Homing (HOME, CiA 402 mode 6): bit d = drive d. Homed until the drive is lost or homed anew;
  // homing now; and how many `home` requests the loop has seen end (every drive of one done or
  // failed).
  std::atomic<std::uint32_t> homed{0};
  std::atomic<std::uint32_t> homing{0};
  std::atomic<std::uint32_t> homings_ended{0};

  // Posted by the other threads. `home` homes the drives of home_mask (set before posting);
  // stop_homing interrupts every homing drive.
  Request enable, disable, quick_stop, fault_reset, clear_fault, home, stop_homing;
  std::atomic<std::uint32_t> home_mask{0};

  // Jog (JOG; the loop runs it itself, docs/jog.md). `jog` starts session jog_session of
  // jog_axis at jog_velocity [mm/s] (by jog_distance [mm] if it is not 0: JOG_DISTANCE), or
  // gives the running one a new velocity (which also refreshes its dead-man): set them before
  // posting. A session the loop has ended is not
  // started again by a refresh that came late. `jog_stop` ramps the running jog to rest.
  Request jog, jog_stop;
  std::atomic<std::uint32_t> jog_axis{0};
  std::atomic<std::uint32_t> jog_session{0};
  std::atomic<double> jog_velocity{0.0};
  std::atomic<double> jog_distance{0.0};
  // Published by the loop when a jog is at rest again: its session and why it ended
  // (protocol::JogEnd), written before jog_ended_session.
  std::atomic<std::uint32_t> jog_end{0};
  std::atomic<std::uint32_t> jog_ended_session{0};
};

}  // namespace gantry::runtime
