#include "gantry/runtime/rt_thread.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cstring>

namespace gantry::runtime {

std::int64_t monotonic_now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

void LatencyHistogram::record(std::int64_t ns) {
  if (ns < 0) ns = 0;
  const std::int64_t us = ns / 1000;
  buckets_[us < kBuckets - 1 ? us : kBuckets - 1].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(ns, std::memory_order_relaxed);
  if (ns < min_ns_.load(std::memory_order_relaxed)) min_ns_.store(ns, std::memory_order_relaxed);
  if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
}

LatencyHistogram::Summary LatencyHistogram::summary() const {
  Summary s;
  s.count = count_.load();
  if (s.count == 0) return s;
  s.min_us = min_ns_.load() / 1000.0;
  s.max_us = max_ns_.load() / 1000.0;
  s.avg_us = static_cast<double>(sum_ns_.load()) / static_cast<double>(s.count) / 1000.0;
  const double want99 = 0.99 * static_cast<double>(s.count);
  const double want999 = 0.999 * static_cast<double>(s.count);
  std::uint64_t acc = 0;
  bool got99 = false;
  for (int i = 0; i < kBuckets; ++i) {
    acc += buckets_[i].load(std::memory_order_relaxed);
    if (!got99 && static_cast<double>(acc) >= want99) {
      s.p99_us = i;
      got99 = true;
    }
    if (static_cast<double>(acc) >= want999) {
      s.p999_us = i;
      break;
    }
  }
  return s;
}

Status lock_process_memory() {
  // Freed memory stays with the process and large blocks come from the heap, not from mmap:
  // otherwise a later allocation anywhere in the process could fault pages in.
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    return {ErrorCode::kSystem,
            std::string("mlockall failed: ") + std::strerror(errno) +
                " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity); page faults may delay cycles"};
  }
  return Status::ok();
}

void RtThread::start(const RtThreadOptions& options, Body body) {
  stop();
  body_ = std::move(body);
  cpu_ = options.cpu;
  stop_ = false;
  running_ = true;
  started_ = false;
  thread_ = std::thread([this, options] {
    pthread_setname_np(pthread_self(), "cycle_loop");  // after the class it runs
    run(options);
  });
  while (!started_.load()) std::this_thread::yield();  // realtime() is valid on return
}

void RtThread::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

namespace {

std::string fifo_refused(int e) {
  std::string why = std::string("SCHED_FIFO refused: ") + std::strerror(e);
  if (e == EPERM) {
    why +=
        " (needs CAP_SYS_NICE or LimitRTPRIO; under systemd with CONFIG_RT_GROUP_SCHED the "
        "service's cgroup may have no RT budget)";
  }
  return why;
}

std::string affinity_refused(int cpu, int e) {
  return "CPU affinity to CPU " + std::to_string(cpu) + " refused: " + std::strerror(e) +
         " (no such CPU, or not in the process's cpuset; see [cycle] rt_cpu)";
}

int set_fifo(int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
}

int set_affinity(int cpu) {
  if (cpu >= CPU_SETSIZE) return EINVAL;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

}  // namespace

Status probe_realtime(const RtThreadOptions& options) {
  std::string why;
  std::thread probe([&] {
    if (options.priority > 0) {
      if (const int e = set_fifo(options.priority); e != 0) why = fifo_refused(e);
    }
    if (options.cpu >= 0) {
      if (const int e = set_affinity(options.cpu); e != 0) {
        why += (why.empty() ? "" : "; ") + affinity_refused(options.cpu, e);
      }
    }
  });
  probe.join();
  if (why.empty()) return Status::ok();
  return {ErrorCode::kSystem, why};
}

std::string RtThread::warning() const {
  std::string why;
  if (const int e = warning_code_.load(); e != 0) why = fifo_refused(e);
  if (const int e = affinity_error_.load(); e != 0) {
    why += (why.empty() ? "" : "; ") + affinity_refused(cpu_, e);
  }
  if (why.empty()) return {};
  return why + "; the loop is NOT real-time";
}

void RtThread::run(RtThreadOptions options) {
  if (options.priority > 0) {
    const int rc = set_fifo(options.priority);
    realtime_ = rc == 0;
    warning_code_ = rc;
  }
  if (options.cpu >= 0) affinity_error_ = set_affinity(options.cpu);
  {
    // Touch the stack the loop will use, so its pages are resident before the first cycle.
    volatile unsigned char* probe =
        static_cast<volatile unsigned char*>(alloca(options.stack_prefault_bytes));
    for (std::size_t i = 0; i < options.stack_prefault_bytes; i += 4096) probe[i] = 0;
  }
  started_ = true;

  const std::int64_t period = options.period_ns;
  std::int64_t next = monotonic_now_ns() + period;
  std::uint64_t missed_by_body = 0;  // periods the previous body ran past
  while (!stop_.load(std::memory_order_relaxed)) {
    timespec ts{static_cast<time_t>(next / 1'000'000'000), static_cast<long>(next % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const std::int64_t woke = monotonic_now_ns();
    latency_.record(woke - next);
    timing_.late_ns = woke - next;
    timing_.woke_ns = woke;
    // Woken a period or more late: the cycle runs with the last grid point that has passed.
    std::int64_t skipped = 0;
    next = cycle_deadline(next, woke, period, &skipped);
    if (skipped > 0) {
      overruns_.fetch_add(static_cast<std::uint64_t>(skipped), std::memory_order_relaxed);
    }
    timing_.missed = static_cast<std::uint64_t>(skipped) + missed_by_body;
    missed_by_body = 0;
    // The body gets the deadline, not the wake-up time: the cycle's protocol schedule (SYNC
    // deadlines) then sits exactly on this thread's grid, whatever the latency of this wake-up.
    body_(next);
    const std::int64_t done = monotonic_now_ns();
    compute_.record(done - woke);
    cycles_.fetch_add(1, std::memory_order_relaxed);
    next += period;
    if (done >= next) {
      // Late: skip the periods already gone and stay on the original grid.
      const std::int64_t missed = (done - next) / period + 1;
      overruns_.fetch_add(static_cast<std::uint64_t>(missed), std::memory_order_relaxed);
      next += missed * period;
      missed_by_body = static_cast<std::uint64_t>(missed);
    }
  }
}

std::int64_t cycle_deadline(std::int64_t next, std::int64_t woke, std::int64_t period,
                            std::int64_t* missed) {
  *missed = woke - next >= period ? (woke - next) / period : 0;
  return next + *missed * period;
}

}  // namespace gantry::runtime
