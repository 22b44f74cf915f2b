#pragma once
// gantryd's configuration: one human-edited TOML file (docs/configuration.md). Parsing names the
// file, the line and the key of every error; unknown keys are errors, so a typo never passes.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gantry/canopen/axis_scale.hpp"
#include "gantry/canopen/homing.hpp"
#include "gantry/motion/axis_group.hpp"
#include "gantry/planner.hpp"
#include "gantry/protocol/bus_access.hpp"
#include "gantry/protocol/machine_envelope.hpp"
#include "gantry/result.hpp"

namespace gantry::daemon::config {

inline constexpr const char* kInProcessBus = "inprocess";

// Homing of one axis by its drive (CiA 402 homing mode 6; docs/configuration.md, [axes.*]).
struct AxisHoming {
  int method = 35;                     // 0x6098; 35 = the current position is home
  double speed_to_switch_mm_s = 10.0;  // 0x6099:1 (at most the axis's velocity limit)
  double speed_to_zero_mm_s = 1.0;     // 0x6099:2 (at most speed_to_switch)
  double acceleration_mm_s2 = 100.0;   // 0x609A (at most the axis's acceleration limit)
  double home_offset_mm = 0.0;         // the home position found reads as this (0x607C)
  double timeout_s = 60.0;             // HOME done or failed within this
  bool required = false;               // jobs refused (not_homed) until the axis is homed
};

struct AxisConfig {
  std::string name;          // one of protocol::kAxisNames
  std::uint8_t node_id = 0;  // its drive (the first of two on a dual-drive axis)
  canopen::AxisScale scale;
  // A dual-drive (gantry) axis, `drives = [first, second]`: the second drive's node and scale
  // ([drives.<node>] counts_per_mm, sign, offset_counts; the axis's where not given), and how far
  // the two drives' actual positions (in mm, each by its own scale) may be apart before FAULT
  // skew. second_node 0: the axis has one drive.
  std::uint8_t second_node = 0;
  canopen::AxisScale second_scale;
  double skew_window_mm = 0.0;
  double min_mm = 0.0;  // workspace soft limits
  double max_mm = 0.0;
  AxisLimits limits;  // machine limits: the ceiling for every job
  AxisHoming homing;
  // [axes.<name>] modes: the axis's lightly damped structural modes (docs/vibration.md). Every
  // one-cycle job is timed so that their residual after the motion stays within
  // [planning] residual_tolerance. `axes` of each is {this axis's index}.
  std::vector<VibrationMode> modes;
};

// [[drives.<node>.sdo]]: a vendor-specific write of the drive's boot, before NMT start.
struct VendorWriteConfig {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::int64_t value = 0;  // as written in the file; signed types may be negative
  std::uint8_t size = 0;   // 1, 2 or 4; 0 = the data type's size in the drive's EDS
  int line = 0;            // of its table, for messages
};

// [drives.<node>]: what the file says about one drive beyond its axis.
struct DriveFileConfig {
  std::uint8_t node_id = 0;
  std::string eds;  // path of its EDS (relative paths resolved against the file's folder); or ""
  std::vector<VendorWriteConfig> sdo;
  int line = 0;
};

// One drive on the bus, in the master's order: the axes' (first) drives in axis order, so that
// drive a is axis a as on a machine with one drive per axis, then the second drives of the
// dual-drive axes in axis order.
struct BusDrive {
  std::uint8_t node_id = 0;
  int axis = 0;
  canopen::AxisScale scale;
  bool second = false;  // the second drive of a dual-drive axis
};

// Drives on the bus at most: the master's table (canopen::kMaxDrives), so 6 axes, 2 of them with
// two drives.
inline constexpr int kMaxBusDrives = 8;

struct Config {
  std::string source;  // the file it came from

  // [can]
  std::string interface = "can0";  // or "inprocess": the simulated bus inside the process
  std::uint32_t bitrate = 1'000'000;
  // [cycle]
  std::uint32_t cycle_period_us = 1000;
  int rt_priority = 80;
  int rt_cpu = -1;  // -1: no affinity
  std::uint32_t ring_slots = 4096;
  std::uint32_t lead_ms = 250;   // setpoints queued ahead of the RT loop (the planner's lead)
  bool require_realtime = true;  // refuse to start without SCHED_FIFO, the affinity, mlockall
  std::uint32_t overrun_fault_cycles = 5;  // consecutive late cycles: FAULT cycle_overrun; 0 = off
  std::uint32_t max_late_us = 20'000;      // a wake-up this late: FAULT cycle_overrun; 0 = off
  // [protocol]
  std::uint32_t protocol_base_id = 0x680;
  std::uint32_t status_period_ms = 250;
  bool bus_jobs = true;
  int max_job_points = 1000;
  int job_queue = 4;
  long max_job_segments = 100'000;  // repetitions x (via points - 1) of one job
  int max_job_duration_s = 86'400;  // the longest one job may run
  // [canopen]
  std::uint8_t master_node_id = 0x7F;
  // A drive that does not answer its boot, or goes silent, is booted again after boot_retry_ms,
  // the wait doubling up to boot_retry_max_ms, and at once when it is heard (docs/operations.md,
  // "Drives that come up late"). 0 = no retries: gantryd exits when a boot times out.
  std::uint32_t boot_retry_ms = 500;
  std::uint32_t boot_retry_max_ms = 5000;
  // [heartbeat]
  std::uint16_t master_heartbeat_ms = 100;          // the master's producer period
  std::uint16_t drive_consumer_heartbeat_ms = 300;  // drives' timeout on the master (0x1016)
  std::uint16_t drive_producer_heartbeat_ms = 100;  // drives' own period (0x1017)
  // [trace]: cycles of the last job kept for gantryctl trace (docs/trace.md), allocated at start
  // (about 270 bytes each, sized for kMaxAxes); `seconds` in the file is turned into cycles.
  std::uint32_t trace_cycles = 30'000;
  // Cycles at rest kept after a job's last setpoint: the drives settle, and a mode's ringing
  // shows for gantryctl identify (docs/vibration.md: a few periods of the mode).
  std::uint32_t trace_settle_cycles = 50;
  // [jog]: a jog with no JOG frame for this long ramps to rest (the dead-man, docs/jog.md)
  std::uint32_t jog_deadman_ms = 200;
  // [supervision]
  double following_error_mm = 1.0;  // 0x6065 window, converted per axis to counts
  int tpdo_silence_cycles = 3;
  std::uint32_t error_passive_ms = 1000;  // CAN controller error passive this long: fault; 0 = off
  std::uint32_t underrun_fault_cycles = 1;  // empty ring cycles during a move: FAULT 6
  // [planning]
  // The point-to-point construction's jerk-ramp width (PlanOptions::jerk_ramp) for every job
  // that does not give its own (a job file's [options] jerk_ramp): bus jobs always take it.
  double jerk_ramp = PlanOptions{}.jerk_ramp;
  // The residual vibration allowed of the axes' modes after a job [mm] (PlanOptions).
  double residual_tolerance = PlanOptions{}.residual_tolerance;
  // Windowed planning of 5455 / 545 jobs (PlanOptions::windowing: kAuto or kOff) for every job
  // that does not choose (a job file's [options] windowed).
  PlanOptions::Windowing windowing = PlanOptions{}.windowing;
  // The evaluation budget of a short job's windowed search (PlanOptions::
  // max_windowed_refine_evaluations) for every job that does not give its own (a job file's
  // [options] windowed_budget); 0: until the search converges.
  int windowed_budget = PlanOptions{}.max_windowed_refine_evaluations;
  // [access] (docs/security.md)
  protocol::BusAccess bus_access;         // bus_commands; bus_jobs is kept above and applied on top
  std::string control_socket;             // path of the local control socket; empty: none
  std::string control_group = "gantryd";  // the group its peers may belong to
  // [axes.<name>]: 1 to kMaxAxes axes, in the order x, y, z, a, b, c (protocol/axes.hpp)
  std::vector<AxisConfig> axes;
  // [drives.<node>], by node id; nodes without a table have no EDS and no vendor writes.
  std::vector<DriveFileConfig> drives;

  bool inprocess() const { return interface == kInProcessBus; }
  // The workspace and machine limits, for the job check.
  protocol::MachineEnvelope machine() const;
  // Every drive on the bus (BusDrive's order).
  std::vector<BusDrive> bus_drives() const;
  // 0x6065 following error window of one axis's (first) drive, or of a drive with this scale, in
  // drive counts (rounded up).
  std::uint32_t following_error_counts(int axis) const;
  std::uint32_t following_error_counts(const canopen::AxisScale& scale) const;
  // The [drives.<node>] table of a node, nullptr if it has none.
  const DriveFileConfig* drive(std::uint8_t node_id) const;
  // What the master writes for homing one axis (0x6098, 0x6099, 0x609A, 0x607C in counts) and
  // its timeout.
  canopen::HomingSetup homing_setup(int axis) const;
  // Every axis's modes, each acting on its own axis, in the order of the axes: what a one-cycle
  // job is timed against (PlanOptions::suppress_modes).
  std::vector<VibrationMode> vibration_modes() const;
  canopen::HomingSetup homing_setup(int axis, const canopen::AxisScale& scale) const;
  // Axes with require_homing, as a mask (bit a = axis a).
  std::uint8_t homing_required_mask() const;
};

struct Loaded {
  Config config;
  std::vector<std::string> warnings;  // e.g. a bus load above the warning threshold
};

Result<Loaded> parse_config(std::string_view text, const std::string& source);

// The state machine's settings as the configuration gives them (ids, max points, bus jobs on/off,
// machine envelope, queue length), so that none of them is forgotten.
motion::AxisGroupSettings axis_group_settings(const Config& config);

}  // namespace gantry::daemon::config
