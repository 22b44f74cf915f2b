#include "gantry/canopen/heartbeat_producer.hpp"

#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

HeartbeatProducer::HeartbeatProducer(const HeartbeatProducerConfig& config) : config_(config) {
  if (config_.period_ns <= 0) config_.period_ns = 1;
}

void HeartbeatProducer::start(std::int64_t now) {
  running_ = true;
  start_ = now;
  next_ = now;
  k_ = 0;
}

can::Frame HeartbeatProducer::make_frame() const {
  can::Frame f;
  f.id = kCobHeartbeat + config_.node_id;
  f.len = 1;
  f.data[0] = static_cast<std::uint8_t>(config_.state);
  return f;
}

int HeartbeatProducer::poll(std::int64_t now, can::FrameSink& out) {
  if (!running_ || now < next_) return 0;
  out.push(make_frame());
  ++sent_;
  // Catching up with a burst of heartbeats would tell the consumers nothing; one is enough.
  k_ += static_cast<std::uint64_t>((now - next_) / config_.period_ns) + 1;
  next_ = start_ + static_cast<std::int64_t>(k_) * config_.period_ns;
  return 1;
}

}  // namespace gantry::canopen
