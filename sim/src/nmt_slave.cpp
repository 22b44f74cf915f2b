#include "gantry/sim/nmt_slave.hpp"

#include <algorithm>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cob_id.hpp"

namespace gantry::sim {

namespace {

namespace od = canopen::od;

constexpr std::int64_t kMsNs = 1'000'000;

// 0x1016 sub n: bits 16..22 the watched node, bits 0..15 the time in ms.
constexpr std::uint8_t consumer_node(std::int64_t entry) {
  return static_cast<std::uint8_t>((entry >> 16) & canopen::kNodeIdMask);
}
constexpr std::int64_t consumer_ms(std::int64_t entry) { return entry & 0xFFFF; }

}  // namespace

std::int64_t NmtSlave::producer_period_ns() const {
  return od_.get(od::kProducerHeartbeatTime, 0) * kMsNs;
}

std::int64_t NmtSlave::consumer_time_ns() const {
  return consumer_ms(od_.get(od::kConsumerHeartbeatTime, 1)) * kMsNs;
}

void NmtSlave::send_state(can::FrameSink& out) const {
  can::Frame f;
  f.id = canopen::kCobHeartbeat + node_id_;
  f.len = 1;
  f.data[0] = static_cast<std::uint8_t>(state_);
  out.push(f);
}

void NmtSlave::boot(std::int64_t now_ns, can::FrameSink& out) {
  state_ = NmtState::kBootUp;
  consumer_armed_ = false;
  send_state(out);  // the boot-up frame: a heartbeat with state 0
  state_ = NmtState::kPreOperational;
  next_heartbeat_ns_ = now_ns + producer_period_ns();
}

std::optional<NmtCommand> NmtSlave::on_command(const can::Frame& frame) {
  if (frame.len < 2) return std::nullopt;
  const std::uint8_t node = frame.data[1];
  if (node != canopen::kNmtAllNodes && node != node_id_) return std::nullopt;
  const auto command = static_cast<NmtCommand>(frame.data[0]);
  switch (command) {
    case NmtCommand::kStart:
      if (state_ == NmtState::kOperational) return std::nullopt;
      state_ = NmtState::kOperational;
      return command;
    case NmtCommand::kStop:
      state_ = NmtState::kStopped;
      return command;
    case NmtCommand::kEnterPreOperational:
      state_ = NmtState::kPreOperational;
      return command;
    case NmtCommand::kResetNode:
    case NmtCommand::kResetCommunication:
      return command;
  }
  return std::nullopt;  // not a CiA 301 command
}

void NmtSlave::on_heartbeat(std::uint8_t node, std::int64_t now_ns) {
  const std::int64_t entry = od_.get(od::kConsumerHeartbeatTime, 1);
  const std::uint8_t watched = consumer_node(entry);
  if (watched == 0 || watched != node || consumer_ms(entry) == 0) return;
  consumer_armed_ = true;
  consumer_last_ns_ = now_ns;
}

void NmtSlave::producer_time_written(std::int64_t now_ns) {
  next_heartbeat_ns_ = now_ns + producer_period_ns();
}

void NmtSlave::produce(std::int64_t t_ns, bool send, can::FrameSink& out) {
  const std::int64_t period = producer_period_ns();
  if (period <= 0 || state_ == NmtState::kBootUp || t_ns < next_heartbeat_ns_) return;
  if (send) send_state(out);
  next_heartbeat_ns_ += period;
  if (next_heartbeat_ns_ <= t_ns) next_heartbeat_ns_ = t_ns + period;  // after a stall
}

bool NmtSlave::master_lost(std::int64_t t_ns) {
  const std::int64_t timeout = consumer_time_ns();
  if (!consumer_armed_ || timeout == 0 || t_ns - consumer_last_ns_ <= timeout) return false;
  consumer_armed_ = false;
  return true;
}

std::int64_t NmtSlave::next_deadline_ns(bool send, std::int64_t step_ns) const {
  std::int64_t t = std::numeric_limits<std::int64_t>::max();
  if (producer_period_ns() > 0 && send) t = std::min(t, next_heartbeat_ns_);
  const std::int64_t timeout = consumer_time_ns();
  if (consumer_armed_ && timeout > 0) t = std::min(t, consumer_last_ns_ + timeout + step_ns);
  return t;
}

}  // namespace gantry::sim
