// The planner's peak memory on a long windowed job, as gantryd plans it (timing only): the rise
// of the process's peak resident set (VmHWM) while one job of GANTRY_MEMORY_POINTS random via
// points (default 2000) is planned, per segment. It fails if the working set grows back
// (docs/planning.md, "Where the peak is"; the bound is the figure measured when it was written
// with a margin for the allocator). Each test runs in a process of its own (ctest), so the peak
// before planning is this test's own.

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "contour_jobs.hpp"
#include "gantry/planner.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GANTRY_PLAN_MEMORY_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define GANTRY_PLAN_MEMORY_SANITIZED 1
#endif
#endif

namespace gantry {
namespace {

// A field of /proc/self/status in kB (VmHWM: the peak resident set so far), -1 if absent.
long status_kb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  }
  return -1;
}

constexpr int kDefaultPoints = 2000;

int points() {
  const char* env = std::getenv("GANTRY_MEMORY_POINTS");
  return env != nullptr ? std::max(100, std::atoi(env)) : kDefaultPoints;
}

// Bytes of peak resident memory a segment of a windowed 5455 job may cost while it is planned
// with the timing only (the windowed search's L-BFGS storage and the 434 estimate's
// interpolation are most of it). Measured at 2000 points: 2856 bytes (1000: 3194, 3000: 4231,
// 10^4: 4127; NLopt sizes its L-BFGS storage by the job's length), so the default size is held
// to that figure and 25 %, other sizes to the largest figure and 6 %.
constexpr double kBytesPerSegmentAtDefault = 3600.0;
constexpr double kBytesPerSegment = 4500.0;

TEST(PlanMemory, PeakOfALongWindowedJobStaysBounded) {
#ifdef GANTRY_PLAN_MEMORY_SANITIZED
  GTEST_SKIP() << "a sanitizer's shadow memory and quarantine say nothing about the planner's";
#endif
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points = bench::random_points(points(), 7);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.options.lay_out = false;  // as gantryd plans
  const long before = status_kb("VmHWM");
  ASSERT_GT(before, 0);
  const auto p = plan_time_optimal(r);
  const long after = status_kb("VmHWM");
  ASSERT_TRUE(p.is_ok()) << p.error().message;
  EXPECT_EQ(std::string(planning_mode(p.value())), "windowed");
  const int segments = static_cast<int>(r.via_points.rows()) - 1;
  const double per_segment = 1024.0 * static_cast<double>(after - before) / segments;
  std::printf("peak resident memory: %ld kB before planning, %ld kB after; %.0f bytes a segment\n",
              before, after, per_segment);
  EXPECT_LE(per_segment, points() == kDefaultPoints ? kBytesPerSegmentAtDefault : kBytesPerSegment);
}

}  // namespace
}  // namespace gantry
