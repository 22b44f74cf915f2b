// The job file reader (core/src/job_file.cpp, docs/job-file.md): what a full file sets, the
// defaults of a minimal one, and refusals that name the file, the line and the key.
#include "gantry/job_file.hpp"

#include <gtest/gtest.h>

#include <string>

#include "gantry/planner.hpp"

namespace gantry {
namespace {

constexpr const char* kFull = R"(name = "pick"
method = "545"
points = [
  [0.0, 0.0, 0.0],
  [50.0, 20.0, 5.0],
  [100.0, 0.0, 0.0],
]
durations = [0.5, 0.6]

[limits]
velocity = 200
acceleration = 2000
jerk = 3000

[limits.y]
velocity = [-150, 180]

[start]
velocity = [10, 0, 0]

[options]
max_evaluations = 500
jerk_ramp = 0.01
)";

TEST(JobFile, AFullFileSetsEverythingItNames) {
  auto r = parse_job_file(kFull, "pick.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Job& j = r.value();
  EXPECT_EQ(j.name, "pick");
  EXPECT_EQ(j.request.method, Method::k545);
  ASSERT_EQ(j.request.via_points.rows(), 3);
  ASSERT_EQ(j.request.via_points.cols(), 3);
  EXPECT_DOUBLE_EQ(j.request.via_points(1, 0), 50.0);
  EXPECT_DOUBLE_EQ(j.request.via_points(1, 2), 5.0);
  ASSERT_EQ(j.durations.size(), 2u);
  EXPECT_DOUBLE_EQ(j.durations[1], 0.6);
  EXPECT_TRUE(j.has_limits);
  ASSERT_EQ(j.request.limits.axes.size(), 3u);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[0].v_max, 200.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[0].v_min, -200.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[0].a_max, 2000.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[2].j_min, -3000.0);
  // [limits.y] overrides y's velocity only, asymmetrically.
  EXPECT_DOUBLE_EQ(j.request.limits.axes[1].v_min, -150.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[1].v_max, 180.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[1].a_max, 2000.0);
  ASSERT_EQ(j.request.start.velocity.size(), 3u);
  EXPECT_DOUBLE_EQ(j.request.start.velocity[0], 10.0);
  EXPECT_EQ(j.request.options.max_evaluations, 500);
  EXPECT_TRUE(j.has_jerk_ramp);
  EXPECT_DOUBLE_EQ(j.request.options.jerk_ramp, 0.01);
}

TEST(JobFile, AFileOfPointsAloneTakesTheDefaults) {
  auto r = parse_job_file("points = [[0, 0], [10, 5]]\n", "xy.toml");
  ASSERT_TRUE(r.is_ok()) << r.error().message;
  const Job& j = r.value();
  EXPECT_EQ(j.request.method, Method::k5455);
  EXPECT_EQ(j.request.via_points.cols(), 2);
  EXPECT_FALSE(j.has_limits);
  EXPECT_FALSE(j.has_jerk_ramp);
  EXPECT_TRUE(j.durations.empty());
  EXPECT_TRUE(j.request.start.velocity.empty());
  EXPECT_EQ(j.request.repetitions, 1);
}

// The error's code and message for `text`, as job.toml.
Error refusal(const std::string& text) {
  auto r = parse_job_file(text, "job.toml");
  EXPECT_FALSE(r.is_ok()) << text;
  return r.is_ok() ? Error{} : r.error();
}

TEST(JobFile, RefusalsNameTheFileTheLineAndTheKey) {
  const Error unknown = refusal("points = [[0, 0, 0], [1, 1, 1]]\nspeed = 3\n");
  EXPECT_EQ(unknown.code, ErrorCode::kBadInput);
  EXPECT_NE(unknown.message.find("job.toml:2: speed: unknown key"), std::string::npos)
      << unknown.message;
  const Error method = refusal("method = \"5544\"\npoints = [[0, 0, 0], [1, 1, 1]]\n");
  EXPECT_NE(method.message.find("job.toml:1: method: must be"), std::string::npos)
      << method.message;
  const Error none = refusal("name = \"empty\"\n");
  EXPECT_EQ(none.message, "job.toml: points: missing (one [x, y, z] per via point)");
  const Error ragged = refusal("points = [[0, 0, 0], [1, 1]]\n");
  EXPECT_NE(ragged.message.find("job.toml:1: points[1]"), std::string::npos) << ragged.message;
  const Error asym = refusal("points = [[0], [1]]\n[limits]\nvelocity = [10, 20]\n");
  EXPECT_NE(asym.message.find("min < 0 < max"), std::string::npos) << asym.message;
  const Error syntax = refusal("points = [[0, 0, 0]\n");
  EXPECT_NE(syntax.message.find("job.toml:"), std::string::npos) << syntax.message;
}

// [options] windowed_budget reaches the plan: the 8-point pick-and-place (5455, kAuto, the
// paper's Table 2 limits) stops its windowed search after the budget's evaluations, says so, and
// is never shorter than the converged plan; 0 is the default (until the search converges).
TEST(JobFile, AWindowedBudgetBoundsThePlansEvaluations) {
  const std::string pick =
      "method = \"5455\"\n"
      "points = [[50, 50, 20], [50, 50, 150], [120, 100, 190], [250, 180, 200],\n"
      "          [380, 260, 200], [500, 330, 190], [550, 350, 150], [550, 350, 20]]\n"
      "[limits]\nvelocity = 225\nacceleration = 2400\njerk = 2400\n";
  auto plan_with = [&](const std::string& options) {
    auto job = parse_job_file(pick + options, "pick.toml");
    EXPECT_TRUE(job.is_ok()) << job.error().message;
    auto plan = plan_time_optimal(job.value().request);
    EXPECT_TRUE(plan.is_ok()) << plan.error().message;
    return plan.value();
  };
  auto none = parse_job_file(pick, "pick.toml");
  ASSERT_TRUE(none.is_ok());
  EXPECT_FALSE(none.value().has_windowed_budget);
  EXPECT_EQ(none.value().request.options.max_windowed_refine_evaluations, 0);
  auto own = parse_job_file(pick + "[options]\nwindowed_budget = 10\n", "pick.toml");
  ASSERT_TRUE(own.is_ok());
  EXPECT_TRUE(own.value().has_windowed_budget);
  EXPECT_EQ(own.value().request.options.max_windowed_refine_evaluations, 10);

  const Plan converged = plan_with("");
  const Plan ten = plan_with("[options]\nwindowed_budget = 10\n");
  const Plan twenty = plan_with("[options]\nwindowed_budget = 20\n");
  EXPECT_FALSE(converged.budget_exhausted);
  EXPECT_TRUE(ten.budget_exhausted);
  EXPECT_TRUE(twenty.budget_exhausted);
  EXPECT_STREQ(planning_mode(twenty), "windowed");
  // Everything before the windowed search is the same work, so the budget is the difference.
  EXPECT_EQ(twenty.evaluations - ten.evaluations, 10);
  EXPECT_LT(twenty.evaluations, converged.evaluations);
  EXPECT_GE(twenty.metrics.duration, converged.metrics.duration * (1.0 - 1e-12));
  EXPECT_GE(ten.metrics.duration, twenty.metrics.duration * (1.0 - 1e-12));
}

TEST(JobFile, AWindowedBudgetIsAWholeNumberOfEvaluations) {
  const std::string pts = "points = [[0, 0, 0], [1, 1, 1]]\n[options]\n";
  for (const char* bad : {"windowed_budget = -1\n", "windowed_budget = 20.0\n",
                          "windowed_budget = 1000001\n", "windowed_budget = \"20\"\n"}) {
    const Error e = refusal(pts + bad);
    EXPECT_EQ(e.code, ErrorCode::kBadInput) << bad;
    EXPECT_NE(e.message.find("job.toml:3: options.windowed_budget: must be a whole number from 0"),
              std::string::npos)
        << e.message;
  }
}

}  // namespace
}  // namespace gantry
