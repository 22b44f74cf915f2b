#include "alloc_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<std::size_t> g_limit{0};

void* counted(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  const std::size_t limit = g_limit.load(std::memory_order_relaxed);
  if (limit != 0 && size > limit) return nullptr;
  return std::malloc(size ? size : 1);
}
}  // namespace

namespace gantry::testing {
void set_counting(bool on) { g_counting.store(on); }
std::uint64_t allocations() { return g_allocations.load(); }
void set_allocation_limit(std::size_t bytes) { g_limit.store(bytes); }
}  // namespace gantry::testing

namespace gantry::test {
void start_counting_allocations() {
  g_allocations = 0;
  g_counting = true;
}
long stop_counting_allocations() {
  g_counting = false;
  return static_cast<long>(g_allocations.load());
}
}  // namespace gantry::test

void* operator new(std::size_t size) {
  if (void* p = counted(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
