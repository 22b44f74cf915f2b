#pragma once
// The body of the RT loop, one call per cycle: read what arrived, pop one setpoint, hand the
// targets to the CANopen master (RPDOs, then SYNC), publish state. Takes the time as an argument
// and does no waiting of its own, so tests drive it with an injected clock; rt_thread.hpp wraps
// it in a SCHED_FIFO thread with absolute deadlines. No allocation, no locks, no logging (a
// test counts allocations around it).

#include <array>
#include <boost/lockfree/spsc_queue.hpp>
#include <cstdint>

#include "gantry/can/bus.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/axis_scale.hpp"
#include "gantry/canopen/master.hpp"
#include "gantry/controlled_stop.hpp"
#include "gantry/motion/jog.hpp"
#include "gantry/planner.hpp"
#include "gantry/runtime/cycle_timing.hpp"
#include "gantry/runtime/rt_event.hpp"
#include "gantry/runtime/rt_shared.hpp"
#include "gantry/runtime/setpoint_ring.hpp"

namespace gantry::runtime {

namespace motion = daemon::motion;

// Drives the loop can command: the master's table. A drive index is the master's (its
// MasterConfig::drives order), not an axis: on a machine with a dual-drive axis the second drives
// come after the axes' first ones (config::BusDrive).
inline constexpr int kMaxDrives = static_cast<int>(canopen::kMaxDrives);
static_assert(kMaxDrives >= kMaxAxes);
// The stop ramps are planned in fixed-size storage for this many axes.
static_assert(kMaxStopAxes >= kMaxAxes);

struct CycleConfig {
  int axes = 3;
  // Per drive: its scale and the axis whose setpoint it is sent. By default drive d is axis d.
  std::array<canopen::AxisScale, kMaxDrives> scales{};
  std::array<int, kMaxDrives> drive_axis = {0, 1, 2, 3, 4, 5, 6, 7};
  // Per axis: the second drive of a dual-drive axis (-1: one drive), and how far the two drives'
  // actual positions (mm, each by its own scale) may be apart before FAULT skew.
  std::array<int, kMaxAxes> second_drive = {-1, -1, -1, -1, -1, -1};
  std::array<double, kMaxAxes> skew_window_mm{};
  // The CAN controller error passive for longer than this is a fault (FAULT bus_off); 0 = never.
  std::int64_t error_passive_limit_ns = 0;
  double period_s = 0.001;  // one setpoint per cycle
  // The machine limits: the ramp the loop stops on when the ring runs dry keeps within them.
  Limits limits;
  // Consecutive empty cycles during a move that make FAULT setpoint_underrun (the ramp starts at
  // the first; the ring refilling before is the same fault at once).
  std::uint32_t underrun_fault_cycles = 1;
  // Consecutive cycles that ran late (skipped a period) that make FAULT cycle_overrun; 0 = never.
  std::uint32_t overrun_fault_cycles = 0;
  // A wake-up later than this is FAULT cycle_overrun at once; 0 = never.
  std::int64_t max_late_ns = 0;
  // How far a drive's actual position may be from the last one known when it is enabled, beyond
  // what the axis can have moved since at its velocity limit (x 1.5); a drive that was lost
  // (rebooted, bus-off) cannot have moved. The following error window is a fair choice.
  double position_tolerance_mm = 1.0;
  // Jog: per axis its soft limits and (symmetric) machine limits; the dead-man: a jog that gets
  // no JOG frame for this long ramps to rest.
  std::array<motion::JogLimits, kMaxAxes> jog_limits{};
  std::int64_t jog_deadman_ns = 200'000'000;
};

// What the loop commanded in one cycle in which it took a setpoint, for tests and records: the
// setpoint (p, v, a, j of every axis; the held one when idle, with v = a = j = 0), the targets in
// counts, whether every drive was in operation enabled and whether the cycle went out (RPDOs and
// SYNC; not during a bus-off).
struct SentSetpoint {
  Setpoint setpoint;
  std::array<std::int32_t, kMaxDrives> targets{};  // per drive (CycleConfig's drive order)
  bool enabled = false;
  bool from_ring = false;  // taken from the ring this cycle (else held or the loop's own ramp)
  bool sent = false;
  // Per axis: the drive was in operation enabled, not being stopped or disabled, and sent the
  // stream's position (every drive enabled, or a stream moving), so it moved to this setpoint. A
  // drive in any other state is sent its own position and ignores the stream.
  std::array<bool, kMaxDrives> followed{};
  // What the drives reported: each one's position actual value (0x6064, counts) of its last
  // TPDO1, and how many SYNCs ago that TPDO answered (tpdo_age_cycles after this cycle's SYNC:
  // 1 = it answered the previous SYNC, 0 = none since the drive's PDOs started). `sync` counts
  // the cycles that went out (sent), so the TPDO answered SYNC `sync - actual_age`.
  std::array<std::int32_t, kMaxDrives> actual{};
  std::array<std::uint32_t, kMaxDrives> actual_age{};
  std::array<bool, kMaxDrives> actual_valid{};  // fresh feedback from a drive that is not lost
  std::uint64_t sync = 0;
  bool moving = false;  // a job, a stop ramp or the loop's own ramp is moving the axes
  // When the loop woke for this cycle (CycleTiming::woke_ns, else the cycle's time), ns.
  std::int64_t woke_ns = 0;
};
using SetpointTrace = boost::lockfree::spsc_queue<SentSetpoint>;

class CycleLoop {
 public:
  CycleLoop(const CycleConfig& config, can::Bus& bus, canopen::Master& master, SetpointRing& ring,
            RtEventQueue& events, RtShared& shared);

  // Starts the master (boot of every drive). Call once, before the first run_once().
  void start(std::int64_t now);
  // One cycle at time `now`, `timing` saying how late it runs (from the RT thread).
  void run_once(std::int64_t now, const CycleTiming& timing = {});
  // Every cycle that takes a setpoint also pushes what it commanded here (dropped when full). Set
  // it before the loop runs; null = no trace.
  void set_trace(SetpointTrace* trace) { trace_ = trace; }
  // The same records into a second queue: the daemon's job trace (runtime/trace_store.hpp),
  // filled by the housekeeping thread. Set it before the loop runs; null = none.
  void set_job_trace(SetpointTrace* trace) { job_trace_ = trace; }

 private:
  void receive(std::int64_t now);
  void serve_requests(std::int64_t now);
  void take_setpoint(std::int64_t now);
  void use_setpoint(const Setpoint& s, std::int64_t now);
  // After an underrun: drops a setpoint of the job that is over (or its stop ramp).
  void discard(const Setpoint& s, std::int64_t now);
  void start_underrun_ramp(std::int64_t now);
  void follow_underrun_ramp(std::int64_t now);
  // Jog requests of the housekeeping thread: start, new velocity (the dead-man's refresh), stop.
  void serve_jog(std::int64_t now);
  // One cycle of the jog: the dead-man, the generator's next state for its axis, the others held.
  void follow_jog(std::int64_t now);
  void end_jog(std::uint32_t why);
  void finish_job(const Setpoint& s);
  void trace_cycle(bool sent);
  // The drives were told to stop by themselves: nothing more of the stream is sent.
  void abandon_motion();
  // Some drive is powered or the axes move: a drive lost now is a fault (is_fault).
  bool energized() const;
  // RtShared::drives_missing from the master.
  void publish_missing();
  void forward_master_events();
  // Ends of homing: homed flags, and the end of a HOME once every drive of it is over.
  void watch_homing();
  void publish();
  void watch_error_passive(std::int64_t now);
  void watch_timing(const CycleTiming& timing, std::int64_t now);
  // Tracks each drive's actual position; false (and a fault) when one is implausibly far from
  // the last known before or at its enable.
  void track_positions(std::int64_t now);
  bool plausible(std::size_t drive, std::int32_t actual, std::int64_t now);
  // Both drives of each dual-drive axis in operation enabled (and neither homing): their actual
  // positions in mm no farther apart than the axis's skew window, else FAULT skew.
  void watch_skew(std::int64_t now);
  // The drives the loop commands (the master's, at most kMaxDrives).
  std::size_t drives() const;
  // Axis a's position `mm` as every drive of it is sent it (each by its own scale); false if
  // some drive cannot represent it (its previous target is kept).
  bool target_axis(int axis, double mm);
  // A second drive's hold_offset_ from both drives' actual positions now.
  void take_hold_offset(std::size_t d);
  // An axis mask of the drives' bits (bit d): an axis's bit when every drive of it has its bit.
  std::uint32_t axes_of(std::uint32_t drive_bits) const;
  // Latches the first fault for the housekeeping thread; later ones only go to the event queue.
  void latch_fault(FaultSource source, std::uint32_t kind, std::uint8_t node, std::uint32_t code,
                   std::uint32_t detail);
  // The EMCY error code a drive sent last while in error (0 if none), for the FAULT detail.
  std::uint32_t emcy_code_of(std::uint8_t node) const;

  CycleConfig config_;
  can::Bus& bus_;
  canopen::Master& master_;
  SetpointRing& ring_;
  RtEventQueue& events_;
  RtShared& shared_;
  can::BusSink sink_;  // the master's frames go straight to the bus; drops are counted

  std::array<std::int32_t, kMaxDrives> targets_{};  // counts commanded this cycle, per drive
  Setpoint last_{};                                 // the setpoint being held
  bool have_setpoint_ = false;
  bool moving_ = false;
  bool was_enabled_ = false;
  std::uint64_t underrun_run_ = 0;
  // The loop's own stop when the ring ran dry during a move: a controlled stop from the last
  // setpoint's p, v, a (closed form, fixed-size, planned in the cycle it is needed).
  ControlledStop underrun_stop_{};
  bool ramping_ = false;  // following underrun_stop_
  std::uint32_t ramp_cycles_ = 0;
  bool discarding_ = false;  // the job an underrun ended is over: drop what comes for it
  std::uint64_t discarded_ = 0;
  bool from_ring_ = false;
  SetpointTrace* trace_ = nullptr;
  SetpointTrace* job_trace_ = nullptr;
  std::uint64_t syncs_ = 0;          // cycles that went out
  std::int64_t passive_since_ = -1;  // the controller is error passive since then; -1 = it is not
  bool passive_reported_ = false;
  std::uint32_t overrun_run_ = 0;  // consecutive late cycles
  // The last actual position of each drive known to be right, and when; a drive that was lost
  // keeps it until its position is checked at the next enable.
  std::array<std::int32_t, kMaxDrives> known_{};
  std::array<std::int64_t, kMaxDrives> known_at_{};
  std::array<bool, kMaxDrives> known_valid_{}, known_lost_{}, drive_on_{};
  // Per axis: its two drives are beyond the skew window (the fault is raised once per excursion).
  std::array<bool, kMaxAxes> skewed_{};
  // Per drive: the counts a second drive stands off its axis's position, taken while it stands
  // (at the enable, while either drive of its axis homes) and kept in every target after, so no
  // setpoint ever closes a skew by a step; 0 for first drives. Homing levels the beam.
  std::array<std::int32_t, kMaxDrives> hold_offset_{};
  bool was_energized_ = true;  // energized() at the start of the cycle
  std::uint32_t served_[7] = {};
  std::uint32_t homing_ = 0;  // drives homing (bit d), until each is done or failed
  std::uint32_t homed_ = 0;   // drives homed (bit d); published by axis (both drives of one)
  // The jog the loop runs (JogGenerator: closed form, fixed-size).
  motion::JogGenerator jog_{};
  bool jogging_ = false;
  bool jog_by_distance_ = false;  // the jog running is one of JOG_DISTANCE
  int jog_axis_ = 0;
  std::uint32_t jog_session_ = 0;  // the session running, or the last one ended
  std::uint32_t jog_served_ = 0, jog_stop_served_ = 0;
  std::int64_t jog_refreshed_ = 0;  // when the last JOG of the session was served
  std::uint32_t jog_why_ = 0;       // protocol::JogEnd of a stop the loop was told or timed
  std::uint32_t jog_cycles_ = 0;
  bool jog_end_pending_ = false;  // ended this cycle: published after the commanded state
  std::uint32_t jog_end_why_ = 0;
  std::int64_t now_ = 0;
  std::int64_t woke_ = 0;  // this cycle's wake-up (CycleTiming::woke_ns, else now_)
};

}  // namespace gantry::runtime
