#include "gantry/runtime/log_limiter.hpp"

namespace gantry::runtime {

bool LogLimiter::allow(std::uint64_t kind, std::int64_t now, const std::string& label,
                       std::uint64_t* suppressed) {
  auto [it, fresh] = kinds_.try_emplace(kind);
  Kind& k = it->second;
  if (fresh || now - k.window_start >= window_ns_) {
    k.window_start = now;
    k.in_window = 0;
  }
  if (k.in_window >= burst_) {
    ++k.held;
    ++suppressed_total_;
    return false;
  }
  ++k.in_window;
  k.label = label;
  *suppressed = k.held;
  k.held = 0;
  return true;
}

void LogLimiter::flush(std::int64_t now,
                       const std::function<void(const std::string&, std::uint64_t)>& f) {
  for (auto& [kind, k] : kinds_) {
    if (k.held == 0 || now - k.window_start < window_ns_) continue;
    f(k.label, k.held);
    k.held = 0;
  }
}

}  // namespace gantry::runtime
