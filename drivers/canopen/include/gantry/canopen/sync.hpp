#pragma once
// SYNC producer (object 0x1005/0x1006/0x1019). Deadlines are absolute: the k-th SYNC is due at
// start + k * period. A late call never shifts the grid; it sends one SYNC and skips (and counts)
// the periods it missed, so jitter in one cycle cannot accumulate into drift.

#include <cstdint>

#include "gantry/can/frame.hpp"
#include "gantry/can/frame_sink.hpp"

namespace gantry::canopen {

struct SyncConfig {
  std::int64_t period_ns = 1'000'000;
  // 0x1019 synchronous counter overflow value: 0 = SYNC without data; 2..240 = a counter byte
  // running 1..N.
  std::uint8_t counter_overflow = 0;
};

class SyncProducer {
 public:
  explicit SyncProducer(const SyncConfig& config);

  // Puts the grid origin at `now`; the first SYNC is due immediately.
  void start(std::int64_t now);
  void stop() { running_ = false; }
  bool running() const { return running_; }

  bool due(std::int64_t now) const { return running_ && now >= next_; }
  // Sends one SYNC if due and moves the deadline to the next grid point after `now`. Returns the
  // number of SYNCs sent (0 or 1).
  int poll(std::int64_t now, can::FrameSink& out);

  std::int64_t next_deadline() const { return next_; }
  std::uint64_t sent() const { return sent_; }
  std::uint64_t missed() const { return missed_; }            // periods skipped in total
  std::uint64_t last_missed() const { return last_missed_; }  // skipped by the last poll that sent
  std::uint8_t last_counter() const { return counter_; }

  can::Frame make_frame();

 private:
  SyncConfig config_;
  bool running_ = false;
  std::int64_t start_ = 0;
  std::int64_t next_ = 0;
  std::uint64_t k_ = 0;
  std::uint64_t sent_ = 0;
  std::uint64_t missed_ = 0;
  std::uint64_t last_missed_ = 0;
  std::uint8_t counter_ = 0;
};

}  // namespace gantry::canopen
