#pragma once
// How late a cycle of the RT loop ran, as the RT thread measured it: what the loop's overrun
// supervision judges (CycleLoop, [cycle] overrun_fault_cycles and max_late_us). Plain values, so
// the loop stays free of clocks and tests inject them.

#include <cstdint>

namespace gantry::runtime {

struct CycleTiming {
  std::int64_t late_ns = 0;  // wake-up after the deadline the cycle was due at
  // Periods skipped since the previous cycle: a wake-up a period or more late, or a previous
  // cycle whose body ran past the next deadline. 0 = on time.
  std::uint64_t missed = 0;
  // When the RT thread woke for this cycle (CLOCK_MONOTONIC, ns): the job trace's time stamp,
  // which counts the periods a late loop missed where the SYNC count does not. 0 = not measured
  // (tests that inject the time): the cycle's deadline stands for it.
  std::int64_t woke_ns = 0;
};

}  // namespace gantry::runtime
