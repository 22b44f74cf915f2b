// The log rate limit: at most `burst` lines of a kind per window, the rest counted and told with
// the next line let through or in the summary after the window; kinds do not hold each other.

#include "gantry/runtime/log_limiter.hpp"

#include <gtest/gtest.h>

namespace gantry::runtime {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(LogLimiter, HoldsBackBeyondTheBurstAndCountsWhatItHeld) {
  LogLimiter limiter(3, 1000 * kMs);
  std::uint64_t held = 99;
  int allowed = 0;
  for (int i = 0; i < 100; ++i) allowed += limiter.allow(7, i * kMs, "bus_off", &held);
  EXPECT_EQ(allowed, 3);
  EXPECT_EQ(held, 0u) << "nothing was held before the third line";
  EXPECT_EQ(limiter.suppressed_total(), 97u);
  // Another kind is not held back by the first.
  EXPECT_TRUE(limiter.allow(8, 100 * kMs, "error_warning", &held));
  // Within the window: no summary yet; after it, one with the count, then nothing more.
  std::vector<std::pair<std::string, std::uint64_t>> said;
  auto collect = [&](const std::string& l, std::uint64_t n) { said.emplace_back(l, n); };
  limiter.flush(500 * kMs, collect);
  EXPECT_TRUE(said.empty());
  limiter.flush(1000 * kMs, collect);
  ASSERT_EQ(said.size(), 1u);
  EXPECT_EQ(said[0].first, "bus_off");
  EXPECT_EQ(said[0].second, 97u);
  limiter.flush(3000 * kMs, collect);
  EXPECT_EQ(said.size(), 1u);
}

TEST(LogLimiter, TheNextLineAllowedTellsWhatWasHeldBack) {
  LogLimiter limiter(1, 1000 * kMs);
  std::uint64_t held = 0;
  EXPECT_TRUE(limiter.allow(1, 0, "x", &held));
  EXPECT_FALSE(limiter.allow(1, 10 * kMs, "x", &held));
  EXPECT_FALSE(limiter.allow(1, 20 * kMs, "x", &held));
  EXPECT_TRUE(limiter.allow(1, 1000 * kMs, "x", &held));  // a new window
  EXPECT_EQ(held, 2u);
}

}  // namespace
}  // namespace gantry::runtime
