#include "gantry/canopen/heartbeat_consumer.hpp"

#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

const char* to_string(HeartbeatStatus status) {
  switch (status) {
    case HeartbeatStatus::kIdle:
      return "idle";
    case HeartbeatStatus::kWaiting:
      return "waiting for first heartbeat";
    case HeartbeatStatus::kBootTimedOut:
      return "no heartbeat within the boot timeout";
    case HeartbeatStatus::kAlive:
      return "alive";
    case HeartbeatStatus::kLost:
      return "lost";
  }
  return "unknown";
}

HeartbeatConsumer::HeartbeatConsumer(const HeartbeatConsumerConfig& config) : config_(config) {}

void HeartbeatConsumer::start(std::int64_t now) {
  status_ = HeartbeatStatus::kWaiting;
  state_ = NmtState::kUnknown;
  started_ = now;
  last_ = now;
}

bool HeartbeatConsumer::on_frame(const can::Frame& frame, std::int64_t now, EventSink& events) {
  if (frame.id != kCobHeartbeat + config_.node_id || frame.rtr || frame.len < 1) return false;
  ++received_;
  if (status_ == HeartbeatStatus::kIdle) return true;  // not watching: consume, report nothing
  const NmtState previous = state_;
  state_ = nmt_state_from_heartbeat(frame.data[0]);
  last_ = now;
  const std::uint8_t byte = static_cast<std::uint8_t>(frame.data[0] & kHeartbeatStateMask);

  if (status_ == HeartbeatStatus::kLost) {
    events.push({EventKind::kHeartbeatRecovered, config_.node_id, byte, 0, now});
  }
  status_ = HeartbeatStatus::kAlive;

  if (state_ == NmtState::kBootUp && was_operational_) {
    // A boot-up after operation means the node lost its configuration (power glitch, watchdog):
    // its PDO mapping and heartbeat settings are back to defaults until the master re-runs boot.
    events.push({EventKind::kNodeRebooted, config_.node_id, byte, 0, now});
    was_operational_ = false;
  }
  if (state_ == NmtState::kOperational) was_operational_ = true;
  if (previous != state_ && previous != NmtState::kUnknown) {
    events.push({EventKind::kNmtStateChanged, config_.node_id, byte,
                 static_cast<std::uint32_t>(previous), now});
  }
  return true;
}

void HeartbeatConsumer::poll(std::int64_t now, EventSink& events) {
  switch (status_) {
    case HeartbeatStatus::kWaiting:
      if (now - started_ >= config_.boot_timeout_ns) {
        status_ = HeartbeatStatus::kBootTimedOut;
        events.push({EventKind::kHeartbeatBootTimeout, config_.node_id,
                     static_cast<std::uint32_t>(config_.boot_timeout_ns / 1'000'000), 0, now});
      }
      break;
    case HeartbeatStatus::kAlive:
      if (now - last_ > config_.consumer_time_ns) {
        status_ = HeartbeatStatus::kLost;
        events.push({EventKind::kHeartbeatLost, config_.node_id,
                     static_cast<std::uint32_t>((now - last_) / 1'000'000), 0, now});
      }
      break;
    default:
      break;
  }
}

}  // namespace gantry::canopen
