#pragma once
// Counts heap allocations between start and stop, through a replacement of the global operator
// new in alloc_counter.cpp. That file is its own translation unit so the compiler never sees the
// replacement inlined next to a delete (g++ 12 then warns about a mismatched pair).

namespace gantry::test {

void start_counting_allocations();
// Returns the number of allocations since start_counting_allocations().
long stop_counting_allocations();

}  // namespace gantry::test
