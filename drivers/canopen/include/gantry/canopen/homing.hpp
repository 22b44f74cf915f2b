#pragma once
// Homing of one CiA 402 drive in its own homing mode (mode 6, PLCopen MC_Home done by the drive),
// seen from the master: write the homing objects (0x6098 method, 0x6099 speeds, 0x609A
// acceleration, 0x607C home offset) and 0x6060 = 6 by SDO, confirm 0x6061, raise controlword
// bit 4, watch statusword bits 10 / 12 / 13 within a timeout, drop bit 4 and go back to CSP
// (0x6060 = 8, confirmed). While it runs the master sends the drive's actual position as the
// target, so that the first CSP cycle afterwards commands exactly where the drive stands.
//
// Pure logic: SDO transfers go through the master's SdoClient, time is passed in. The SDO part
// allocates (the client does), as the boot sequence does; the cyclic part (controlword(),
// on_feedback()) does not.

#include <array>
#include <cstdint>

#include "gantry/canopen/cia402.hpp"
#include "gantry/canopen/sdo_client.hpp"

namespace gantry::canopen {

struct HomingSetup {
  std::int8_t method = 35;            // 0x6098 (CiA 402: 1..35, 37; 35/37 = current position)
  std::uint32_t speed_to_switch = 0;  // 0x6099:1, counts/s
  std::uint32_t speed_to_zero = 0;    // 0x6099:2, counts/s
  std::uint32_t acceleration = 0;     // 0x609A, counts/s^2
  std::int32_t home_offset = 0;       // 0x607C, counts
  // From start() to homing attained (the SDO writes and the search); the return to CSP after it
  // is bounded by the SDO timeouts and mode_confirm_attempts.
  std::int64_t timeout_ns = 30'000'000'000;
  // Reads of 0x6061 before a mode counts as refused (the drive may take a cycle or two).
  int mode_confirm_attempts = 20;
};

// The CiA 402 homing methods this master accepts in 0x6098 (1..35 and 37; 36 is reserved).
bool valid_homing_method(int method);

enum class HomingPhase : std::uint8_t {
  kIdle,
  kConfiguring,  // SDO: homing objects, 0x6060 = 6, then 0x6061 read until 6
  kStarting,     // one cycle with bit 4 low in mode 6, so the drive sees a rising edge
  kRunning,      // bit 4 high; waiting for attained (bits 12 + 10) or error (bit 13)
  kLeaving,      // bit 4 low, SDO 0x6060 = 8, 0x6061 read until 8
  kDone,
  kFailed,
};
const char* to_string(HomingPhase phase);

class Homing {
 public:
  explicit Homing(std::uint8_t node_id) : node_(node_id) {}
  Homing(const Homing&) = delete;  // SDO callbacks point at this object
  Homing& operator=(const Homing&) = delete;

  // Starts the procedure; the drive must be in operation enabled (else it fails at once).
  void start(const HomingSetup& setup, const Cia402Drive& drive, std::int64_t now, SdoClient& sdo);
  // Drops a running procedure because the drive is gone (restart, reboot, bus-off): bit 4 goes
  // low, nothing more is written (the next boot writes 0x6060 anew).
  void cancel(const char* why, std::int64_t now);
  // Ends a running procedure on request (STOP): bit 4 goes low, so the drive stops by itself, and
  // 0x6060 = 8 is written.
  void stop(std::int64_t now);
  // Advances the SDO part and the timeout, and after a failure the return to CSP once the drive
  // is at rest (at most 5 s later); call every cycle with the drive's latest feedback.
  void poll(const Cia402Drive& drive, std::int64_t now);
  // The controlword to send this cycle, from the CiA 402 state machine's: bit 4 while running.
  std::uint16_t controlword(std::uint16_t base) const;
  // A fresh TPDO1 arrived (counted so that statuswords from before the drive saw bit 4 are not
  // taken for its answer).
  void on_feedback() { ++feedbacks_; }

  HomingPhase phase() const { return phase_; }
  bool active() const {
    return phase_ != HomingPhase::kIdle && phase_ != HomingPhase::kDone &&
           phase_ != HomingPhase::kFailed;
  }
  // Whether the drive may be out of CSP: from the 0x6060 = 6 write until 8 is confirmed.
  bool outside_csp() const { return outside_csp_; }
  // Why it failed (empty unless kFailed): names the node, the phase and the cause.
  const char* failure_reason() const { return reason_.data(); }
  // What failed, for the fault record: 1 SDO, 2 statusword bit 13, 3 timeout, 4 drive left
  // operation enabled, 5 mode not confirmed, 6 cancelled (drive lost), 7 stopped on request.
  std::uint32_t failure_code() const { return failure_code_; }
  std::int32_t home_position() const { return home_position_; }  // actual at attained
  std::int64_t started_at() const { return started_at_; }

  enum Failure : std::uint32_t {
    kSdoFailed = 1,
    kHomingErrorBit = 2,
    kTimedOut = 3,
    kLeftOperationEnabled = 4,
    kModeNotConfirmed = 5,
    kCancelled = 6,
    kStopped = 7,
  };

 private:
  void fail(std::uint32_t code, const char* what);
  void write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size);
  void request_mode(std::int8_t mode);
  void confirm_mode();
  void return_to_csp(const Cia402Drive& drive, std::int64_t now);

  std::uint8_t node_;
  HomingSetup setup_;
  SdoClient* sdo_ = nullptr;  // the master's, set by start()
  unsigned epoch_ = 0;        // answers to an earlier start() or a cancelled one are ignored
  int writes_pending_ = 0;
  HomingPhase phase_ = HomingPhase::kIdle;
  bool outside_csp_ = false;
  std::int8_t wanted_mode_ = kModeCyclicSynchronousPosition;
  bool reading_ = false;  // a 0x6061 read is queued or in flight
  bool mode_confirmed_ = false;
  int confirm_reads_ = 0;
  std::uint32_t feedbacks_ = 0;
  std::int64_t started_at_ = 0;  // start()
  std::int32_t home_position_ = 0;
  std::uint32_t failure_code_ = 0;
  std::array<char, 192> reason_{};
  // After a failure (not a lost drive): 0x6060 = 8 still to write, once the drive is at rest.
  bool back_to_csp_ = false;
  std::int64_t failed_at_ = -1;
  static constexpr std::int64_t kRestWaitNs = 5'000'000'000;
};

}  // namespace gantry::canopen
