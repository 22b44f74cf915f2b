#pragma once
// The master's own heartbeat (0x700 + master node id). Drives watch it through their 0x1016
// consumer entry and react with 0x6007 (quick stop) when it stops; that is what keeps a drive from
// following its last setpoint after the master process dies.

#include <cstdint>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/nmt.hpp"

namespace gantry::canopen {

struct HeartbeatProducerConfig {
  std::uint8_t node_id = 0x7F;
  std::int64_t period_ns = 100'000'000;
  NmtState state = NmtState::kOperational;
};

class HeartbeatProducer {
 public:
  explicit HeartbeatProducer(const HeartbeatProducerConfig& config);

  // The first heartbeat is due at `now`; later ones on the absolute grid now + k * period.
  void start(std::int64_t now);
  void stop() { running_ = false; }
  bool running() const { return running_; }
  void set_state(NmtState state) { config_.state = state; }

  // Sends at most one heartbeat; returns how many were sent.
  int poll(std::int64_t now, can::FrameSink& out);
  std::int64_t next_deadline() const { return next_; }
  std::uint64_t sent() const { return sent_; }

  can::Frame make_frame() const;

 private:
  HeartbeatProducerConfig config_;
  bool running_ = false;
  std::int64_t start_ = 0;
  std::int64_t next_ = 0;
  std::uint64_t k_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace gantry::canopen
