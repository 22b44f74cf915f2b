#pragma once
// Counting replacement of the global operator new (alloc_counter.cpp), shared by every test
// binary that proves a path allocation-free (link gantry_alloc_counter). Kept in its own
// translation unit so the compiler cannot pair an inlined malloc with a sized delete and warn about
// it.

#include <cstddef>
#include <cstdint>

namespace gantry::testing {
void set_counting(bool on);
std::uint64_t allocations();  // since the start of the program, counted while counting is on
// Allocations through operator new larger than `bytes` throw std::bad_alloc (0: no limit), as
// on a machine short of memory; for the tests of the planner's boundary.
void set_allocation_limit(std::size_t bytes);
}  // namespace gantry::testing

namespace gantry::test {
// Resets the count and starts counting; stop returns the allocations since the start.
void start_counting_allocations();
long stop_counting_allocations();
}  // namespace gantry::test
