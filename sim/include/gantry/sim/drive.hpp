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
#include "gantry/sim/cia402_device.hpp"
#include "gantry/sim/fault_injection.hpp"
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

class Drive final : private SdoServer::WriteTarget, private Cia402Device::Emcy {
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
  double slipped_mm() const { return device_.slipped_mm(); }
  void clear_injected_faults() { faults_ = FaultInjection{}; }
  // Raises a drive fault now (fault reaction, then fault) and sends EMCY `code`.
  void inject_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out);
  const FaultInjection& injected_faults() const { return faults_; }

  // --- observation ---
  std::uint8_t node_id() const { return config_.node_id; }
  NmtState nmt_state() const { return nmt_.state(); }
  Cia402State state() const { return device_.state(); }
  std::uint16_t statusword() const { return device_.statusword(); }
  std::int32_t actual_position() const;  // counts, as in 0x6064
  std::int32_t target_position() const;  // counts, 0x607A
  std::int32_t following_error() const;  // counts, 0x60F4
  std::uint16_t error_code() const;      // 0x603F
  std::uint64_t sync_count() const { return sync_count_; }
  const AxisModel& axis() const { return axis_; }
  const HomingMotion& homing() const { return homing_; }
  // Counts added to the position since the last homing (0x607C at the home position found).
  std::int64_t home_shift_counts() const { return device_.home_shift_counts(); }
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
  void send_emcy(std::uint16_t code, can::FrameSink& out) override;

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

  void substep(std::int64_t t_ns, can::FrameSink& out);

  DriveConfig config_;
  ObjectDictionary od_;
  AxisModel axis_;
  HomingMotion homing_;
  SetpointRecord record_;
  FaultInjection faults_;
  Cia402Device device_{Cia402DeviceConfig{config_.sensors, config_.fault_reaction_ns,
                                          config_.reset_comm_needed_after_heartbeat_loss},
                       od_,
                       axis_,
                       homing_,
                       faults_,
                       *this};

  bool started_ = false;
  NmtSlave nmt_{config_.node_id, od_};
  std::int64_t model_time_ns_ = 0;  // time the axis has been integrated to
  std::uint64_t sync_count_ = 0;

  bool target_fresh_ = false;  // 0x607A written since the last SYNC
  Pdo pdo_{od_};
  SdoServer sdo_{config_.node_id, od_, *this};
  std::vector<DelayedFrame> delayed_;
};

}  // namespace gantry::sim
