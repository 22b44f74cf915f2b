#include "gantry/canopen/sync.hpp"

#include "gantry/canopen/cob_id.hpp"

namespace gantry::canopen {

SyncProducer::SyncProducer(const SyncConfig& config) : config_(config) {
  if (config_.period_ns <= 0) config_.period_ns = 1;
}

void SyncProducer::start(std::int64_t now) {
  running_ = true;
  start_ = now;
  next_ = now;
  k_ = 0;
  counter_ = 0;
  last_missed_ = 0;
}

can::Frame SyncProducer::make_frame() {
  can::Frame f;
  f.id = kCobSync;
  if (config_.counter_overflow >= 2) {
    // The counter counts SYNCs actually sent, so a consumer sees 1..N without gaps even when the
    // producer skipped periods; the skipped periods are reported through missed() instead.
    counter_ = static_cast<std::uint8_t>(counter_ >= config_.counter_overflow ? 1 : counter_ + 1);
    f.len = 1;
    f.data[0] = counter_;
  }
  return f;
}

int SyncProducer::poll(std::int64_t now, can::FrameSink& out) {
  if (!due(now)) return 0;
  out.push(make_frame());
  ++sent_;
  // How many whole grid points have passed since the one that was due; those SYNCs are not sent
  // late, they are skipped, because a late SYNC would sample the drives at the wrong instant.
  const auto behind = static_cast<std::uint64_t>((now - next_) / config_.period_ns);
  last_missed_ = behind;
  missed_ += behind;
  k_ += behind + 1;
  next_ = start_ + static_cast<std::int64_t>(k_) * config_.period_ns;
  return 1;
}

}  // namespace gantry::canopen
