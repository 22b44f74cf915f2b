#include "gantry/canopen/homing.hpp"

#include <cstdio>

namespace gantry::canopen {

bool valid_homing_method(int method) { return (method >= 1 && method <= 35) || method == 37; }

const char* to_string(HomingPhase phase) {
  switch (phase) {
    case HomingPhase::kIdle:
      return "idle";
    case HomingPhase::kConfiguring:
      return "configuring";
    case HomingPhase::kStarting:
      return "starting";
    case HomingPhase::kRunning:
      return "running";
    case HomingPhase::kLeaving:
      return "returning to CSP";
    case HomingPhase::kDone:
      return "done";
    case HomingPhase::kFailed:
      return "failed";
  }
  return "unknown";
}

void Homing::start(const HomingSetup& setup, const Cia402Drive& drive, std::int64_t now,
                   SdoClient& sdo) {
  setup_ = setup;
  sdo_ = &sdo;
  ++epoch_;
  reason_[0] = '\0';
  failure_code_ = 0;
  feedbacks_ = 0;
  started_at_ = now;
  mode_confirmed_ = false;
  reading_ = false;
  confirm_reads_ = 0;
  writes_pending_ = 0;
  phase_ = HomingPhase::kConfiguring;
  if (!drive.has_feedback() || !drive.operation_enabled()) {
    fail(kLeftOperationEnabled, "the drive is not in operation enabled");
    return;
  }
  namespace o = od;
  write(o::kHomingMethod, 0, static_cast<std::uint8_t>(setup.method), 1);
  write(o::kHomingSpeeds, 1, setup.speed_to_switch, 4);
  write(o::kHomingSpeeds, 2, setup.speed_to_zero, 4);
  write(o::kHomingAcceleration, 0, setup.acceleration, 4);
  write(o::kHomeOffset, 0, static_cast<std::uint32_t>(setup.home_offset), 4);
  request_mode(kModeHoming);
}

void Homing::write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
  ++writes_pending_;
  const unsigned epoch = epoch_;
  sdo_->download(node_, index, sub, value, size, [this, epoch](const SdoResult& r) {
    if (epoch != epoch_ || !active()) return;
    --writes_pending_;
    if (!r.ok()) {
      std::snprintf(reason_.data(), reason_.size(), "%s", r.message.c_str());
      fail(kSdoFailed, nullptr);
    }
  });
}

void Homing::request_mode(std::int8_t mode) {
  wanted_mode_ = mode;
  mode_confirmed_ = false;
  confirm_reads_ = 0;
  // From the write of 6 on, bit 13 is the homing error, not a following error; CSP counts again
  // only once 0x6061 says 8.
  outside_csp_ = true;
  write(od::kModesOfOperation, 0, static_cast<std::uint8_t>(mode), 1);
}

void Homing::confirm_mode() {
  reading_ = true;
  ++confirm_reads_;
  const unsigned epoch = epoch_;
  sdo_->upload(node_, od::kModesDisplay, 0, [this, epoch](const SdoResult& r) {
    if (epoch != epoch_ || !active()) return;
    reading_ = false;
    if (!r.ok()) {
      std::snprintf(reason_.data(), reason_.size(), "%s", r.message.c_str());
      fail(kSdoFailed, nullptr);
      return;
    }
    if (r.as_i32() == wanted_mode_) {
      mode_confirmed_ = true;
    } else if (confirm_reads_ >= setup_.mode_confirm_attempts) {
      std::snprintf(reason_.data(), reason_.size(),
                    "node %u: 0x6061 shows mode %d, not %d, after %d reads", node_, r.as_i32(),
                    wanted_mode_, confirm_reads_);
      fail(kModeNotConfirmed, nullptr);
    }
  });
}

void Homing::cancel(const char* why, std::int64_t now) {
  (void)now;
  if (!active()) return;
  ++epoch_;  // the transfers still queued answer into nothing
  fail(kCancelled, why);
}

void Homing::stop(std::int64_t now) {
  (void)now;
  if (!active()) return;
  ++epoch_;
  fail(kStopped, "stopped on request");
}

void Homing::fail(std::uint32_t code, const char* what) {
  const HomingPhase at = phase_;
  phase_ = HomingPhase::kFailed;
  failed_at_ = -1;  // taken at the next poll(): fail() has no clock
  failure_code_ = code;
  if (what != nullptr) {
    std::snprintf(reason_.data(), reason_.size(), "node %u homing (%s): %s", node_, to_string(at),
                  what);
  }
  // Back to CSP (bit 4 is already low: controlword() sets it only while running) once the drive
  // has come to rest on its own homing deceleration (poll()), so it follows the master again. A
  // failure of that write shows at the next boot, which writes 0x6060 anew.
  back_to_csp_ = outside_csp_ && sdo_ != nullptr && code != kCancelled;
}

void Homing::return_to_csp(const Cia402Drive& drive, std::int64_t now) {
  // At rest (bit 10 in mode 6 after an interruption or an error), out of operation enabled (the
  // drive stopped anyway), or after a bounded wait.
  const bool at_rest = (drive.statusword() & statusword::kTargetReached) != 0;
  if (!back_to_csp_ || (drive.operation_enabled() && !at_rest && now - failed_at_ < kRestWaitNs)) {
    return;
  }
  back_to_csp_ = false;
  const unsigned epoch = epoch_;
  sdo_->download(node_, od::kModesOfOperation, 0,
                 static_cast<std::uint8_t>(kModeCyclicSynchronousPosition), 1,
                 [this, epoch](const SdoResult& r) {
                   if (epoch == epoch_ && r.ok()) outside_csp_ = false;
                 });
}

void Homing::poll(const Cia402Drive& drive, std::int64_t now) {
  if (phase_ == HomingPhase::kFailed) {
    if (failed_at_ < 0) failed_at_ = now;
    return_to_csp(drive, now);
  }
  if (!active()) return;
  if (!drive.has_feedback()) {
    fail(kLeftOperationEnabled, "the drive's feedback went stale");
    return;
  }
  if (!drive.operation_enabled()) {
    char what[96];
    std::snprintf(what, sizeof what,
                  "the drive left operation enabled (state '%s', statusword "
                  "0x%04X)",
                  to_string(drive.state()), drive.statusword());
    fail(kLeftOperationEnabled, what);
    return;
  }
  switch (phase_) {
    case HomingPhase::kConfiguring:
      if (mode_confirmed_) {
        phase_ = HomingPhase::kStarting;
      } else if (writes_pending_ == 0 && !reading_) {
        confirm_mode();
      }
      break;
    case HomingPhase::kStarting:
      phase_ = HomingPhase::kRunning;
      feedbacks_ = 0;
      break;
    case HomingPhase::kRunning: {
      // A statusword counts once the drive has seen bit 4: it samples TPDO1 at the SYNC before
      // it applies the RPDO of that cycle, so the first feedback after the edge is the old one.
      const std::uint16_t sw = drive.statusword();
      if (feedbacks_ >= 2 && (sw & statusword::kHomingError) != 0) {
        char what[96];
        std::snprintf(what, sizeof what, "the drive reports a homing error (statusword 0x%04X)",
                      sw);
        fail(kHomingErrorBit, what);
      } else if (feedbacks_ >= 2 && (sw & statusword::kHomingAttained) != 0 &&
                 (sw & statusword::kTargetReached) != 0) {
        home_position_ = drive.position_actual();
        phase_ = HomingPhase::kLeaving;
        request_mode(kModeCyclicSynchronousPosition);
      } else if (now - started_at_ > setup_.timeout_ns) {
        char what[96];
        std::snprintf(what, sizeof what, "not attained within %.3f s (statusword 0x%04X)",
                      static_cast<double>(setup_.timeout_ns) * 1e-9, sw);
        fail(kTimedOut, what);
      }
      break;
    }
    case HomingPhase::kLeaving:
      if (mode_confirmed_) {
        outside_csp_ = false;
        phase_ = HomingPhase::kDone;
      } else if (writes_pending_ == 0 && !reading_) {
        confirm_mode();
      }
      break;
    default:
      break;
  }
}

std::uint16_t Homing::controlword(std::uint16_t base) const {
  const std::uint16_t without = base & static_cast<std::uint16_t>(~controlword::kHomingStart);
  const bool enabling = (base & controlword::kCommandBits) == controlword::kEnableOperation;
  return phase_ == HomingPhase::kRunning && enabling
             ? static_cast<std::uint16_t>(without | controlword::kHomingStart)
             : without;
}

}  // namespace gantry::canopen
