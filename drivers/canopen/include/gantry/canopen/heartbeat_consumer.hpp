#pragma once
// Watches one node's heartbeat. CiA 301 consumers only arm at the first heartbeat, which would let
// a drive that never comes up go unnoticed; so a boot timeout runs from start() until the first
// one.

#include <cstdint>

#include "gantry/can/frame.hpp"
#include "gantry/canopen/event.hpp"
#include "gantry/canopen/nmt.hpp"

namespace gantry::canopen {

struct HeartbeatConsumerConfig {
  std::uint8_t node_id = 1;
  std::int64_t consumer_time_ns = 250'000'000;   // silence longer than this = lost
  std::int64_t boot_timeout_ns = 5'000'000'000;  // no first heartbeat within this = event
};

enum class HeartbeatStatus : std::uint8_t {
  kIdle,          // start() not called
  kWaiting,       // waiting for the first heartbeat
  kBootTimedOut,  // still waiting, boot timeout already reported
  kAlive,
  kLost,
};

const char* to_string(HeartbeatStatus status);

class HeartbeatConsumer {
 public:
  explicit HeartbeatConsumer(const HeartbeatConsumerConfig& config);

  void start(std::int64_t now);
  void stop() { status_ = HeartbeatStatus::kIdle; }

  // Returns true if the frame was this node's heartbeat (consumed).
  bool on_frame(const can::Frame& frame, std::int64_t now, EventSink& events);
  // Checks the boot timeout and the consumer time.
  void poll(std::int64_t now, EventSink& events);

  // The master resets a node on purpose sometimes; then its boot-up is not a surprise reboot.
  void expect_boot_up() { was_operational_ = false; }
  // The master started the node (NMT start after its boot): a boot-up from now on is a reboot,
  // even if no operational heartbeat has arrived yet.
  void node_started() { was_operational_ = true; }

  HeartbeatStatus status() const { return status_; }
  NmtState state() const { return state_; }
  std::int64_t last_seen_ns() const { return last_; }
  std::uint64_t received() const { return received_; }
  std::uint8_t node_id() const { return config_.node_id; }

 private:
  HeartbeatConsumerConfig config_;
  HeartbeatStatus status_ = HeartbeatStatus::kIdle;
  NmtState state_ = NmtState::kUnknown;
  bool was_operational_ = false;
  std::int64_t started_ = 0;
  std::int64_t last_ = 0;
  std::uint64_t received_ = 0;
};

}  // namespace gantry::canopen
