#pragma once
// The device side of CiA 402 in a simulated drive: what entering a state does to the axis (brake,
// stop ramps, the start of CSP), the modes of operation with a mode change held back while
// halted, the CSP interpolation of 0x607A between SYNCs, homing (mode 6) and its statusword bits,
// the following error check (0x6065 / 0x6066), the reaction to a lost master (0x6007), and the
// feedback objects 0x6041, 0x6064 and 0x60F4. Built on the pure state machine
// (cia402_state_machine.hpp); the drive (sim::Drive) owns the bus side (NMT, PDO, SDO) and
// composes this part.
//
// Pure like the drive: a time value in, EMCY frames out through the drive (Emcy), which decides
// whether they reach the bus. Works on the dictionary, axis, homing and fault injection it is
// given, which must outlive it.

#include <cstdint>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/sim/axis_model.hpp"
#include "gantry/sim/cia402_state_machine.hpp"
#include "gantry/sim/fault_injection.hpp"
#include "gantry/sim/homing.hpp"
#include "gantry/sim/object_dictionary.hpp"

namespace gantry::sim {

struct Cia402DeviceConfig {
  HomingSensors sensors;                       // what homing (mode 6) looks for
  std::int64_t fault_reaction_ns = 1'000'000;  // time spent in fault reaction active
  // After a lost master, a fault reset is ignored until reset_communication() (DriveConfig).
  bool reset_comm_needed_after_heartbeat_loss = false;
};

// 0x1001 bits for an error code: generic always, communication for the communication and
// protocol classes (0x81xx, 0x82xx), device profile specific for CiA 402's motion (0x86xx).
std::uint8_t error_register_for(std::uint16_t code);

class Cia402Device {
 public:
  // Where the device's EMCY goes: the drive sends it when its NMT state allows.
  class Emcy {
   public:
    virtual void send_emcy(std::uint16_t code, can::FrameSink& out) = 0;

   protected:
    ~Emcy() = default;
  };

  Cia402Device(const Cia402DeviceConfig& config, ObjectDictionary& od, AxisModel& axis,
               HomingMotion& homing, const FaultInjection& faults, Emcy& emcy)
      : config_(config), od_(od), axis_(axis), homing_(homing), faults_(faults), emcy_(emcy) {}

  // Adds the CiA 402 objects (0x6007, 0x603F..0x60F4 with the homing ones) to a dictionary
  // being built, at their defaults: CSP and homing supported, 1 ms interpolation period.
  // The error register 0x1001, which the device also sets, is the communication profile's.
  static void add_objects(ObjectDictionary& od);

  // The write rules of the CiA 402 objects (modes 0, 6 and 8 only, supported homing methods, no
  // homing object while homing, quick stop option 4 reserved): 0 or an SDO abort code; 0 for any
  // other object.
  std::uint32_t validate_write(const Entry& entry, std::int64_t value) const;

  // --- life cycle ---
  // Power on: not ready to switch on until boot().
  void power_up() { state_ = Cia402State::kNotReadyToSwitchOn; }
  // The end of a (re)boot: the drive's own initialisation ends in switch on disabled; the
  // controlword in the dictionary is the last one seen.
  void boot(std::int64_t now_ns);
  // NMT reset node (the dictionary restored by the caller): the axis held where it stands, the
  // homing gone, not ready to switch on until boot().
  void reset_application();
  // NMT reset communication: re-arms the fault reset after a lost master.
  void reset_communication() { master_lost_latched_ = false; }

  // --- inputs ---
  // A stored controlword (0x6040) and mode of operation (0x6060).
  void on_controlword(std::uint16_t cw, std::int64_t now_ns, can::FrameSink& out);
  void on_mode_written(std::int64_t mode, std::int64_t now_ns);
  // At a SYNC, after the RPDOs are applied: in CSP the target 0x607A takes effect now.
  void on_sync(std::int64_t now_ns);
  // The master's heartbeat lost: the abort connection option (0x6007) acts.
  void on_master_lost(std::int64_t now_ns, can::FrameSink& out);
  // A drive fault now (fault reaction, then fault) with EMCY `code`.
  void raise_fault(std::uint16_t code, std::int64_t now_ns, can::FrameSink& out);

  // One sub-step of the axis ending at t_ns: the demand (CSP or homing), the axis, the stop ramp
  // and fault reaction ending, the following error check; the feedback objects updated.
  void step(std::int64_t t_ns, can::FrameSink& out);
  // 0x6041, 0x6064, 0x60F4 from the state and the axis.
  void update_feedback();

  // When step() must run next (the model's own step while something is timed, 1 ms while
  // enabled or while `watch_each_ms`), from `model_ns`, the time the axis is integrated to.
  std::int64_t next_deadline_ns(std::int64_t model_ns, bool watch_each_ms) const;

  // --- observation ---
  Cia402State state() const { return state_; }
  std::uint16_t statusword() const;
  bool following() const;    // operation enabled, CSP, not halted
  bool homing_mode() const;  // operation enabled, mode 6 displayed
  // Counts added to the position since the last homing (0x607C at the home position found).
  std::int64_t home_shift_counts() const { return home_shift_; }
  double slipped_mm() const { return slipped_mm_; }

 private:
  void enter(Cia402State next, std::int64_t now_ns);
  void begin_quick_stop(std::int64_t now_ns);
  void start_homing();
  void take_home();                   // on homing attained: the home position found reads as 0x607C
  std::uint16_t homing_bits() const;  // statusword bits 10, 12, 13 in mode 6
  void hold_demand(std::int64_t now_ns);  // CSP from where the demand is
  double counts_to_mm(std::int64_t counts) const;

  Cia402DeviceConfig config_;
  ObjectDictionary& od_;
  AxisModel& axis_;
  HomingMotion& homing_;
  const FaultInjection& faults_;
  Emcy& emcy_;

  Cia402State state_ = Cia402State::kNotReadyToSwitchOn;
  std::int64_t state_since_ns_ = 0;
  std::int64_t home_shift_ = 0;
  double slipped_mm_ = 0.0;  // FaultInjection::slip_mm_per_s, integrated

  // Following error supervision.
  bool fe_outside_ = false;
  std::int64_t fe_since_ns_ = 0;

  // CSP interpolation of the demand between SYNCs over the interpolation period 0x60C2.
  double interp_from_mm_ = 0.0;
  double interp_to_mm_ = 0.0;
  std::int64_t interp_start_ns_ = 0;

  std::uint16_t last_controlword_ = 0;
  bool mode_change_pending_ = false;  // 0x6060 written while halted; 0x6061 follows on release
  bool master_lost_latched_ = false;  // for reset_comm_needed_after_heartbeat_loss
};

}  // namespace gantry::sim
