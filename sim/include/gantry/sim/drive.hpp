#pragma once
// One simulated CiA 402 drive node (CiA 301 slave + CiA 402 drive profile, CSP mode) as pure
// logic, in the manner of lely-core: frames and a time value go in, frames come out through a
// sink the caller provides. No sockets, no clock, no threads: the caller owns the bus and time.
//
// Time is any monotonic nanosecond count; it must not go backwards between calls. A Drive is not
// thread-safe: one thread owns it (and its Network).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/nmt.hpp"
#include "gantry/sim/axis_model.hpp"
#include "gantry/sim/cia402_state_machine.hpp"
#include "gantry/sim/homing.hpp"
#include "gantry/sim/nmt_slave.hpp"
#include "gantry/sim/object_dictionary.hpp"
#include "gantry/sim/pdo.hpp"
#include "gantry/sim/sdo_server.hpp"
#include "gantry/sim/setpoint_record.hpp"

namespace gantry::sim {

// The states and codes of CiA 301 / 402, by the names the master uses (drivers/canopen); the
// behaviour behind them is the simulator's own, an independent check of the master's.
using canopen::Cia402State;
using canopen::NmtState;
namespace emcy = canopen::emcy;

// Misbehaviour switched on at run time, per drive.
struct FaultInjection {
  bool silent = false;               // the drive sends nothing at all (it still listens)
  bool heartbeat_stopped = false;    // no heartbeat frames, everything else normal
  bool tpdo_dropped = false;         // TPDOs are sampled but not sent
  std::int64_t sdo_delay_ns = 0;     // every SDO reply is held back this long
  std::uint32_t sdo_abort_code = 0;  // non-zero: every SDO request is answered with this abort
  // Added to every position the drive reports and takes (0x6064, 0x607A): an encoder whose
  // reference moved, e.g. an incremental one back at 0 after a reboot. The axis does not move.
  std::int32_t position_offset = 0;
  // Slip: while the drive is in operation enabled its measured position (0x6064) drifts from
  // where its loop holds the axis at this rate, mm/s of the drive's own direction, as when a
  // belt or pinion of one end of a gantry beam slips and its encoder on the load side sees it.
  // What has drifted stays (the beam is racked) after the slip is switched off.
  double slip_mm_per_s = 0.0;
};

// The simulated drive's manufacturer object (sub 1 motor pole pairs U8, sub 2 current limit mA
// U32, sub 3 commutation offset I16): a place for a master's vendor-specific boot writes.
inline constexpr std::uint16_t kVendorParameters = 0x2000;

struct DriveConfig {
  std::uint8_t node_id = 1;
  AxisParams axis;
  std::string device_name = "gantry-sim CiA 402 drive";
  std::uint32_t vendor_id = 0x00000000;  // unassigned vendor: this is a simulator
  std::uint32_t product_code = 0x67530402;
  std::uint32_t revision = 0x00010000;
  std::size_t record_capacity = 1u << 20;      // setpoints kept (about 17 min at 1 kHz)
  std::int64_t fault_reaction_ns = 1'000'000;  // time spent in fault reaction active
  // Quirk of some real drives, for testing masters: once the master's heartbeat was lost, a fault
  // reset is ignored until an NMT reset communication (or reset node).
  bool reset_comm_needed_after_heartbeat_loss = false;
  // The switches and index pulse homing (mode 6) looks for.
  HomingSensors sensors;
  // Its supply, in ns from Network::start (gantry-sim --late, --absent, --vanish): on at
  // power_on_ns (< 0: never); off at power_off_ns (< 0: never) until power_off_ns +
  // power_off_for_ns (power_off_for_ns < 0: for good). Drive::start ignores these.
  std::int64_t power_on_ns = 0;
  std::int64_t power_off_ns = -1;
  std::int64_t power_off_for_ns = -1;
};

class Drive final : private SdoServer::WriteTarget {
 public:
  explicit Drive(const DriveConfig& config);
  // The SDO server keeps references into the drive: it stays where it was made.
  Drive(const Drive&) = delete;
  Drive& operator=(const Drive&) = delete;

  // Power on: initialisation, boot-up frame, pre-operational. Frames before start() are ignored.
  void start(std::int64_t now_ns, can::FrameSink& out);

  // Supply off: hears and sends nothing, keeps no timers. On again: a cold start, the dictionary
  // back to its defaults and a boot-up frame, as when a real drive's supply returns.
  void power_off() { started_ = false; }
  void power_on(std::int64_t now_ns, can::FrameSink& out);
  bool powered() const { return started_; }
  // One received frame. Brings the model up to now_ns first, so SYNC samples the state at now.
  void handle(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);

  // Integrates the axis to now_ns and runs every timer (heartbeat production, master heartbeat
  // watch, following error timeout, delayed SDO replies, fault reaction).
  void advance(std::int64_t now_ns, can::FrameSink& out);

  // The latest time by which advance() should be called again for the timers and the supervision
  // to act on time (the program sleeps until then when no frame arrives). Frames may come sooner.
  std::int64_t next_deadline_ns() const;

  // --- fault injection (takes effect at the next frame or advance) ---
  void set_silent(bool on) { faults_.silent = on; }
  void set_heartbeat_stopped(bool on) { faults_.heartbeat_stopped = on; }
  void set_tpdo_dropped(bool on) { faults_.tpdo_dropped = on; }
  void set_sdo_delay_ms(std::uint32_t ms) { faults_.sdo_delay_ns = std::int64_t{ms} * 1'000'000; }
  void set_sdo_abort(std::uint32_t code) { faults_.sdo_abort_code = code; }
  void set_position_offset(std::int32_t counts) { faults_.position_offset = counts; }
  void set_slip(double mm_per_s) { faults_.slip_mm_per_s = mm_per_s; }
  double slipped_mm() const { return slipped_mm_; }
  void clear_injected_faults() { faults_ = FaultInjection{}; }
  // Raises a drive fault now (fault reaction, then fault) and sends EMCY `code`.
  void inject_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out);
  const FaultInjection& injected_faults() const { return faults_; }

  // --- observation ---
  std::uint8_t node_id() const { return config_.node_id; }
  NmtState nmt_state() const { return nmt_.state(); }
  Cia402State state() const { return state_; }
  std::uint16_t statusword() const;
  std::int32_t actual_position() const;  // counts, as in 0x6064
  std::int32_t target_position() const;  // counts, 0x607A
  std::int32_t following_error() const;  // counts, 0x60F4
  std::uint16_t error_code() const;      // 0x603F
  std::uint64_t sync_count() const { return sync_count_; }
  const AxisModel& axis() const { return axis_; }
  const HomingMotion& homing() const { return homing_; }
  // Counts added to the position since the last homing (0x607C at the home position found).
  std::int64_t home_shift_counts() const { return home_shift_; }
  ObjectDictionary& dictionary() { return od_; }
  const ObjectDictionary& dictionary() const { return od_; }
  SetpointRecord& record() { return record_; }
  const SetpointRecord& record() const { return record_; }
  const DriveConfig& config() const { return config_; }

 private:
  struct DelayedFrame {
    std::int64_t due_ns;
    can::Frame frame;
  };
  struct NullSink final : can::FrameSink {
    void push(const can::Frame&) override {}
  };

  void build_dictionary();
  void boot(std::int64_t now_ns, can::FrameSink& out);
  // Where the drive's frames go: `out`, or nowhere while it is silent (fault injection); its
  // TPDOs also go nowhere while they are dropped.
  static can::FrameSink& nowhere();
  can::FrameSink& wire(can::FrameSink& out);
  can::FrameSink& tpdo_wire(can::FrameSink& out);
  void send(const can::Frame& frame, can::FrameSink& out);
  void send_emcy(std::uint16_t code, can::FrameSink& out);

  void on_nmt(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);
  void on_sync(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);
  void on_sdo(const can::Frame& frame, std::int64_t now_ns, can::FrameSink& out);
  void on_rpdo(const can::Frame& frame, can::FrameSink& out);

  // The SDO server's reply, held back while an SDO delay is injected.
  void sdo_reply(const can::Frame& reply, std::int64_t now_ns, can::FrameSink& out);

  // SdoServer::WriteTarget, also applied to RPDO data: the object-specific write rules and the
  // side effects of a stored value.
  std::uint32_t validate_write(const Entry& entry, std::int64_t value) const override;
  void store(Entry& entry, std::int64_t value, std::int64_t now_ns, can::FrameSink& out) override;

  // CiA 402.
  void on_controlword(std::uint16_t cw, std::int64_t now_ns, can::FrameSink& out);
  void enter(Cia402State next, std::int64_t now_ns);
  void raise_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out);
  void begin_quick_stop(std::int64_t now_ns);
  void on_master_lost(std::int64_t now_ns, can::FrameSink& out);
  bool following() const;    // operation enabled, CSP, not halted
  bool homing_mode() const;  // operation enabled, mode 6 displayed
  void start_homing();
  void take_home();                   // on homing attained: the home position found reads as 0x607C
  std::uint16_t homing_bits() const;  // statusword bits 10, 12, 13 in mode 6
  void update_feedback();             // 0x6041, 0x6064, 0x60F4 from the state and the model
  void substep(std::int64_t t_ns, can::FrameSink& out);
  double counts_to_mm(std::int64_t counts) const;

  DriveConfig config_;
  ObjectDictionary od_;
  AxisModel axis_;
  HomingMotion homing_;
  std::int64_t home_shift_ = 0;
  double slipped_mm_ = 0.0;  // FaultInjection::slip_mm_per_s, integrated
  SetpointRecord record_;
  FaultInjection faults_;

  bool started_ = false;
  NmtSlave nmt_{config_.node_id, od_};
  Cia402State state_ = Cia402State::kNotReadyToSwitchOn;
  std::int64_t state_since_ns_ = 0;
  std::int64_t model_time_ns_ = 0;  // time the axis has been integrated to
  std::uint64_t sync_count_ = 0;

  // Following error supervision.
  bool fe_outside_ = false;
  std::int64_t fe_since_ns_ = 0;

  // CSP interpolation of the demand between SYNCs over the interpolation period 0x60C2.
  double interp_from_mm_ = 0.0;
  double interp_to_mm_ = 0.0;
  std::int64_t interp_start_ns_ = 0;
  bool target_fresh_ = false;  // 0x607A written since the last SYNC

  std::uint16_t last_controlword_ = 0;
  bool mode_change_pending_ = false;  // 0x6060 written while halted; 0x6061 follows on release
  bool master_lost_latched_ = false;  // for reset_comm_needed_after_heartbeat_loss
  Pdo pdo_{od_};
  SdoServer sdo_{config_.node_id, od_, *this};
  std::vector<DelayedFrame> delayed_;
};

}  // namespace gantry::sim
