#pragma once
// Counting replacement of the global operator new (alloc_counter.cpp). Kept in its own translation
// unit so the compiler cannot pair an inlined malloc with a sized delete and warn about it.

#include <cstdint>

namespace gantry::canopen::testing {
void set_counting(bool on);
std::uint64_t allocations();
}  // namespace gantry::canopen::testing
