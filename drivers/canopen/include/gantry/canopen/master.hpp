#pragma once
// The CANopen master for a handful of CSP drives: boots and configures each drive over SDO, then,
// once per cycle, sends every drive its RPDO1 (controlword + target) followed by one SYNC, and
// supervises what comes back (TPDO1, heartbeats, EMCY, the CiA 402 state). Pure logic: frames in,
// frames out, time passed in. cycle(), on_frame() for PDO/heartbeat/EMCY traffic and poll() once
// boot is over do not allocate.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/emcy.hpp"
#include "gantry/canopen/event.hpp"
#include "gantry/canopen/heartbeat_consumer.hpp"
#include "gantry/canopen/heartbeat_producer.hpp"
#include "gantry/canopen/node_boot.hpp"
#include "gantry/canopen/sdo_client.hpp"
#include "gantry/canopen/sync.hpp"
#include "gantry/result.hpp"

namespace gantry::canopen {

inline constexpr std::size_t kMaxDrives = 8;
inline constexpr std::size_t kEventCapacity = 256;

struct MasterConfig {
  std::uint8_t node_id = 0x7F;              // the master's heartbeat goes out on 0x700 + this
  std::uint32_t cycle_period_us = 1000;     // SYNC period (0x1006 of the master), 0x60C2 on drives
  std::uint8_t sync_counter_overflow = 0;   // 0x1019: 0 = no counter, 2..240
  std::uint16_t heartbeat_period_ms = 100;  // the master's own heartbeat
  // How long the master tolerates silence from a drive's heartbeat (its consumer time), and how
  // long it waits for the first one.
  std::int64_t drive_heartbeat_timeout_ns = 300'000'000;
  std::int64_t boot_timeout_ns = 10'000'000'000;
  // A drive that does not answer its boot (SDO timeout: not powered yet, held by STO, cable) or
  // whose heartbeat stops once it was configured is missing: its boot is tried again after
  // boot_retry_initial_ns, the wait doubling up to boot_retry_max_ns, and at once when its boot-up
  // or a heartbeat is heard. 0 = no retries: a boot that times out fails (kBootFailed).
  std::int64_t boot_retry_initial_ns = 0;
  std::int64_t boot_retry_max_ns = 0;
  int max_missed_tpdo = 3;  // cycles without TPDO1 before the drive's feedback counts as lost
  // Largest change of a drive's target between two cycles; larger steps are refused (the previous
  // target is sent again and kTargetRejected raised, detail = the step refused). 0 = no check.
  // DriveSetup::max_target_step_counts overrides it per drive.
  std::int32_t max_target_step_counts = 0;
  SdoClientConfig sdo;
  Cia402Config cia402;
  // One entry per drive. node_id and the drive-side values are taken from here; cycle_period_us
  // and master_node_id are overwritten with the master's own so they cannot disagree.
  std::vector<DriveSetup> drives;
};

// OK when the configuration is usable, else kBadInput and what is wrong with it.
Status validate(const MasterConfig& config);

struct CycleReport {
  bool sent = false;                 // RPDOs + SYNC went out
  std::uint32_t missed_periods = 0;  // SYNC periods skipped because the call came late
  std::uint8_t rpdos = 0;            // drives that got an RPDO
};

enum class TargetRejection : std::uint32_t { kStepTooLarge = 1 };

struct DriveStatus {
  std::uint8_t node = 0;
  BootPhase boot = BootPhase::kIdle;
  NmtState nmt = NmtState::kUnknown;
  HeartbeatStatus heartbeat = HeartbeatStatus::kIdle;
  Cia402State state = Cia402State::kUnknown;
  std::uint16_t statusword = 0;
  std::int32_t position_actual = 0;
  std::int32_t target = 0;            // last target sent
  std::uint32_t tpdo_age_cycles = 0;  // SYNCs since the last TPDO1
  bool feedback_fresh = false;
  bool lost = false;  // needs a new boot (reboot, bus-off, ...)
  // Not there (boot timed out, heartbeat stopped, rebooted): its boot is retried by the master
  // (MasterConfig::boot_retry_initial_ns).
  bool missing = false;
  Cia402Request request = Cia402Request::kNone;
  RequestStatus request_status = RequestStatus::kIdle;
  HomingPhase homing = HomingPhase::kIdle;
};

class Master {
 public:
  explicit Master(const MasterConfig& config);
  Master(const Master&) = delete;
  Master& operator=(const Master&) = delete;

  std::size_t drive_count() const { return drives_.size(); }
  const MasterConfig& config() const { return config_; }

  // Starts the master heartbeat, the heartbeat consumers and the boot of every drive.
  void start(std::int64_t now);
  // Runs boot again for one drive (after a reboot, heartbeat loss or bus-off). With
  // reset_communication an NMT reset communication goes first, which some drives need before
  // they accept a fault reset after a communication loss.
  void restart_drive(std::size_t drive, std::int64_t now, can::FrameSink& out,
                     bool reset_communication);
  // Bus-off: no frames got through, so nothing cached can be trusted. Stops the cycle, marks
  // every drive lost and raises kBusOff; cycle() sends nothing (no SYNC, no RPDO) until
  // restart_drive() has been called for a drive once the bus is back.
  void on_bus_off(std::int64_t now);
  bool bus_off() const { return bus_off_; }

  // Every received frame goes here.
  void on_frame(const can::Frame& frame, std::int64_t now, can::FrameSink& out);
  // Non-cyclic work: boot sequencing, SDO timeouts and retries, heartbeat supervision, the master
  // heartbeat. Call it often during boot; during the cycle calling it each cycle is fine.
  void poll(std::int64_t now, can::FrameSink& out);
  bool booted() const;  // every drive finished its boot sequence and none is missing
  // A drive's boot failed for a reason a retry cannot mend (a refused write, not a CiA 402
  // drive); a missing drive is not a failure.
  bool boot_failed() const;
  // Booted, started and not lost or missing: the drive can be enabled.
  bool configured(std::size_t drive) const;

  // One cycle: supervision, then RPDO1 for every drive (targets[i] for drive i while it is in
  // operation enabled, its own actual position otherwise), then SYNC. The first call puts the SYNC
  // grid origin at `now`. A call before the next deadline sends nothing.
  CycleReport cycle(std::int64_t now, std::span<const std::int32_t> targets, can::FrameSink& out);
  std::int64_t next_cycle_deadline() const { return sync_.next_deadline(); }
  bool cycle_running() const { return sync_.running(); }
  void stop_cycle() { sync_.stop(); }

  // CiA 402 requests; they progress inside cycle().
  void enable(std::int64_t now);
  void disable(std::int64_t now);
  void quick_stop(std::int64_t now);
  void fault_reset(std::int64_t now);
  bool all_enabled() const;
  // Homing of one drive in its own homing mode with DriveSetup::homing (homing.hpp); it progresses
  // inside cycle() and ends with kHomingDone or kHomingFailed. While it runs the drive is sent its
  // actual position (targets[] is ignored for it), and after it that is the drive's target.
  void home(std::size_t drive, std::int64_t now);
  const Homing& homing(std::size_t i) const { return drives_[i]->homing; }
  // Interrupts a running homing (bit 4 falls, the drive stops on its own; back to CSP): it ends
  // with kHomingFailed, code Homing::kStopped.
  void stop_homing(std::size_t drive, std::int64_t now);
  // Homing runs or the drive is not back in CSP yet: it is sent its actual position.
  bool homing_busy(std::size_t i) const {
    return drives_[i]->homing.active() || drives_[i]->homing.outside_csp();
  }

  DriveStatus status(std::size_t drive) const;
  Cia402Drive& drive(std::size_t i) { return drives_[i]->cia402; }
  const Cia402Drive& drive(std::size_t i) const { return drives_[i]->cia402; }
  const NodeBoot& boot(std::size_t i) const { return drives_[i]->boot; }
  const HeartbeatConsumer& heartbeat(std::size_t i) const { return drives_[i]->heartbeat; }
  const EmcyConsumer& emcy(std::size_t i) const { return drives_[i]->emcy; }
  SdoClient& sdo() { return sdo_; }
  const SyncProducer& sync() const { return sync_; }

  std::optional<Event> pop_event() { return events_.pop(); }
  std::uint64_t events_dropped() const { return events_.dropped(); }

 private:
  struct Drive {
    Drive(const DriveSetup& setup, const MasterConfig& config);
    std::uint8_t node;
    NodeBoot boot;
    HeartbeatConsumer heartbeat;
    EmcyConsumer emcy;
    Cia402Drive cia402;
    HomingSetup homing_setup;
    Homing homing;
    bool homing_reported = true;  // kHomingDone / kHomingFailed pushed for the last home()
    bool pdo_active = false;      // booted and started: TPDO1 is expected every SYNC
    bool lost = false;
    bool silent = false;
    bool boot_reported = false;
    bool missing = false;          // see DriveStatus::missing
    std::int64_t retry_at = 0;     // when the next boot of a missing drive starts
    std::int64_t retry_delay = 0;  // the back-off in force
    std::uint32_t syncs_since_tpdo = 0;
    std::int32_t target = 0;
    bool target_valid = false;
    std::int32_t max_step = 0;  // 0 = no check
  };

  void supervise(Drive& d, std::int64_t now);
  // The drive is not there: nothing of it is used until its boot, retried after the back-off
  // (or at once when it is heard), has run again. `object` = index << 8 | subindex of the boot
  // step that timed out, 0 when its heartbeat stopped.
  void go_missing(Drive& d, std::int64_t now, can::FrameSink& out, std::uint32_t object);
  void retry_boot(Drive& d, std::int64_t now);
  bool retries() const { return config_.boot_retry_initial_ns > 0; }
  // Advances the drive's homing; true if it was homing when the cycle began (or is still out of
  // CSP): then it is sent its actual position.
  bool step_homing(Drive& d, std::int64_t now);
  void cancel_homing(Drive& d, const char* why, std::int64_t now);
  void report_homing(Drive& d, std::int64_t now);

  MasterConfig config_;
  SdoClient sdo_;
  SyncProducer sync_;
  HeartbeatProducer heartbeat_;
  std::vector<std::unique_ptr<Drive>> drives_;
  std::array<std::int8_t, 128> by_node_{};
  EventQueue<kEventCapacity> events_;
  bool bus_off_ = false;  // since on_bus_off(), until a drive is restarted
};

}  // namespace gantry::canopen
