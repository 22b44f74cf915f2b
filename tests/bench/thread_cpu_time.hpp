#pragma once
// The calling thread's CPU time: what a planning phase costs, without the time other processes
// preempt it for on a shared machine (the caches they share are still in it).

#include <ctime>

namespace gantry::bench {

inline double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

}  // namespace gantry::bench
