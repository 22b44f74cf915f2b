#pragma once
// Boot and configuration of one CiA 402 drive, as a sequence of SDO steps driven by the answers:
// confirm the node answers (0x1000, 0x1018), put it in pre-operational, map RPDO1/TPDO1 for cyclic
// synchronous position, disable the other PDOs, select CSP and confirm it, set the interpolation
// period, the heartbeats and the reaction to a lost master, then start the node. Every value comes
// from DriveSetup; the sequence itself holds no numbers of its own. The vendor's own writes
// (DriveSetup::vendor_writes) come last, before the start.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/homing.hpp"
#include "gantry/canopen/nmt.hpp"
#include "gantry/canopen/sdo_client.hpp"
#include "gantry/result.hpp"

namespace gantry::canopen {

// A write the drive's vendor asks for (e.g. a motor parameter in 0x2000..0x5FFF), made after the
// master's own objects and before NMT start: the configuration's [[drives.<node>.sdo]].
struct VendorWrite {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;  // as sent: the low `size` bytes
  std::uint8_t size = 4;    // 1, 2 or 4
};

struct DriveSetup {
  std::uint8_t node_id = 1;
  std::uint8_t master_node_id = 0x7F;    // whose heartbeat the drive watches (0x1016)
  std::uint32_t cycle_period_us = 1000;  // SYNC period = 0x60C2 interpolation time period
  // 0x1016 sub 1: the drive's consumer time for the master's heartbeat. Past it the drive
  // performs the 0x6007 action.
  std::uint16_t master_heartbeat_timeout_ms = 300;
  std::uint16_t producer_heartbeat_ms = 100;  // 0x1017: the drive's own heartbeat period
  // 0x6007 abort connection option code. CiA 402: 0 no action, 1 fault, 2 disable voltage,
  // 3 quick stop. Quick stop brings the axis to rest on its ramp when the master is gone.
  std::int16_t abort_connection_option = 3;
  std::uint32_t following_error_window = 10'000;            // 0x6065, position units (counts)
  std::optional<std::uint16_t> following_error_timeout_ms;  // 0x6066, written only if set
  std::int8_t mode_of_operation = kModeCyclicSynchronousPosition;  // 0x6060
  bool require_cia402_profile = true;  // 0x1000 low word must be 402 (0x0192)
  int mode_confirm_attempts = 5;       // reads of 0x6061 before the mode counts as refused
  // The master's guard for this drive: largest change of its target between two cycles (counts);
  // 0 = MasterConfig::max_target_step_counts. Not written to the drive.
  std::int32_t max_target_step_counts = 0;
  std::vector<VendorWrite> vendor_writes;  // in this order, just before NMT start
  // What Master::home() writes and waits for (not part of the boot sequence).
  HomingSetup homing;
};

// 0x60C2 as (units, power of ten): e.g. 1000 µs -> (1, -3), 500 µs -> (5, -4). nullopt when the
// period cannot be written exactly (units are one byte).
struct InterpolationPeriod {
  std::uint8_t units = 0;
  std::int8_t exponent = 0;
};
std::optional<InterpolationPeriod> interpolation_period(std::uint32_t period_us);

struct Identity {
  std::uint32_t device_type = 0;
  std::uint32_t vendor_id = 0;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0;
  std::uint32_t serial = 0;
};

enum class BootStepKind : std::uint8_t { kRead, kWrite, kConfirm, kNmt };
enum class BootCheck : std::uint8_t {
  kNone,
  kDeviceType,  // store as device type, check the profile if required
  kVendorId,
  kProductCode,
  kRevision,
  kSerial,
};

struct BootStep {
  std::string name;
  BootStepKind kind = BootStepKind::kWrite;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;  // written value, or the value a kConfirm read must return
  std::uint8_t size = 0;    // bytes written / compared
  BootCheck check = BootCheck::kNone;
  NmtCommand nmt = NmtCommand::kStart;
};

// "write 0x1A00:02 = 0x60640020" / "read 0x1018:01" / "NMT start".
std::string describe(const BootStep& step);

enum class BootPhase : std::uint8_t { kIdle, kRunning, kDone, kFailed };
const char* to_string(BootPhase phase);

class NodeBoot {
 public:
  explicit NodeBoot(const DriveSetup& setup);
  NodeBoot(const NodeBoot&) = delete;  // SDO callbacks point at this object
  NodeBoot& operator=(const NodeBoot&) = delete;

  // The sequence for a setup, in order; kBadInput if the setup cannot be written (e.g. a period
  // 0x60C2 cannot express).
  static Result<std::vector<BootStep>> plan(const DriveSetup& setup);

  void start(std::int64_t now);
  // Advances: evaluates an arrived SDO answer, issues the next step. NMT steps go straight to
  // `out`; SDO steps are queued on `sdo` (which sends them in its own poll()).
  void poll(std::int64_t now, SdoClient& sdo, can::FrameSink& out);

  BootPhase phase() const { return phase_; }
  std::size_t step_index() const { return index_; }  // 0-based index of the current step
  std::size_t step_count() const { return steps_.size(); }
  const std::vector<BootStep>& steps() const { return steps_; }
  // "step 12/35: RPDO1 map target position (write 0x1600:02 = 0x607A0020)"
  std::string progress() const;
  // Names the step, the object and the SDO abort text; empty unless kFailed.
  const std::string& failure() const { return failure_; }
  std::uint32_t failure_abort_code() const { return failure_abort_; }
  const Identity& identity() const { return identity_; }
  const DriveSetup& setup() const { return setup_; }

 private:
  void fail(std::string why, std::uint32_t abort_code);
  void evaluate(const SdoResult& r);

  DriveSetup setup_;
  std::string plan_error_;  // why steps_ is empty, if plan() refused the setup
  std::vector<BootStep> steps_;
  BootPhase phase_ = BootPhase::kIdle;
  std::size_t index_ = 0;
  bool waiting_ = false;
  std::optional<SdoResult> answer_;
  unsigned epoch_ = 0;  // answers from before a restart are ignored
  int confirm_attempts_ = 0;
  Identity identity_;
  std::string failure_;
  std::uint32_t failure_abort_ = 0;
};

}  // namespace gantry::canopen
