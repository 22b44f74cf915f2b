#pragma once
// The fixed-period real-time thread: SCHED_FIFO at a configured priority and CPU, absolute
// deadlines on CLOCK_MONOTONIC (next = start + k * period; a late cycle skips the periods it
// missed and stays on the grid), wake-up latency and compute time measured as cyclictest does.
// When FIFO or memory locking is not permitted it runs anyway and says so.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "gantry/result.hpp"
#include "gantry/runtime/cycle_timing.hpp"

namespace gantry::runtime {

struct RtThreadOptions {
  std::int64_t period_ns = 1'000'000;
  int priority = 80;  // SCHED_FIFO priority; 0 = normal scheduling (tests, demos)
  int cpu = -1;       // pin to this CPU; -1 = no affinity
  std::size_t stack_prefault_bytes = 256 * 1024;
};

// Wake-up latency histogram in microseconds (the last bucket collects everything above).
class LatencyHistogram {
 public:
  static constexpr int kBuckets = 10001;
  void record(std::int64_t latency_ns);
  struct Summary {
    std::uint64_t count = 0;
    double min_us = 0, avg_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  };
  Summary summary() const;

 private:
  std::array<std::atomic<std::uint64_t>, kBuckets> buckets_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> sum_ns_{0}, min_ns_{INT64_MAX}, max_ns_{0};
};

// The deadline a cycle runs with when the thread woke at `woke` for deadline `next` (both on the
// grid's clock): `next`, or, when it woke a whole period or more late (the process was stopped,
// the machine stalled), the last grid point that has passed; `missed` gets the points skipped.
// The body's time is then never more than a period old, so frames it receives are not stamped
// seconds in the past (a drive's heartbeats waiting in the socket would look that old).
std::int64_t cycle_deadline(std::int64_t next, std::int64_t woke, std::int64_t period,
                            std::int64_t* missed);

class RtThread {
 public:
  using Body = std::function<void(std::int64_t now_ns)>;
  ~RtThread() { stop(); }

  // Starts the thread; `body` runs once per period with that period's deadline (absolute
  // monotonic ns). Returns at once.
  void start(const RtThreadOptions& options, Body body);
  void stop();
  bool running() const { return running_.load(); }

  // After start(): whether SCHED_FIFO was granted; warning() says what was refused (FIFO, the
  // CPU affinity), empty when nothing was.
  bool realtime() const { return realtime_.load(); }
  std::string warning() const;

  const LatencyHistogram& latency() const { return latency_; }
  const LatencyHistogram& compute() const { return compute_; }  // body run time
  std::uint64_t overruns() const { return overruns_.load(); }   // missed periods
  std::uint64_t cycles() const { return cycles_.load(); }
  // Inside the body only (the RT thread's own): how late this cycle runs.
  const CycleTiming& timing() const { return timing_; }

 private:
  void run(RtThreadOptions options);

  Body body_;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false}, realtime_{false}, started_{false};
  std::atomic<int> warning_code_{0};
  std::atomic<int> affinity_error_{0};
  int cpu_ = -1;
  LatencyHistogram latency_, compute_;
  std::atomic<std::uint64_t> overruns_{0}, cycles_{0};
  CycleTiming timing_;  // written and read on the RT thread only
};

// Locks the process's memory and keeps the allocator from returning or mmapping memory, so the
// RT loop never page-faults. OK on success, else kSystem and why it could not (errno's text).
Status lock_process_memory();

// Tries, on a short-lived thread, what RtThread::start will ask for: SCHED_FIFO at the priority
// and the CPU affinity. OK when both are granted, else kSystem and why not (every refusal, one
// sentence each, with errno's text). Run it before anything touches the bus, to refuse to start
// rather than run without.
Status probe_realtime(const RtThreadOptions& options);

std::int64_t monotonic_now_ns();

}  // namespace gantry::runtime
