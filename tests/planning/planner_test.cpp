#include "gantry/planner.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace gantry {
namespace {

TEST(Smoke, PointToPoint) {
  for (Method m : kAllMethods) {
    PlanRequest r;
    r.method = m;
    r.via_points.resize(2, 3);
    r.via_points << 0, 0, 0, 300, 200, 100;
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    auto p = plan_time_optimal(r);
    ASSERT_TRUE(p.is_ok()) << p.error().message;
    std::printf("%s %.6f evals %d ratio %.4f\n", to_string(m), p.value().metrics.duration,
                p.value().evaluations, p.value().metrics.duration / 1.945706);
  }
}

}  // namespace
}  // namespace gantry
