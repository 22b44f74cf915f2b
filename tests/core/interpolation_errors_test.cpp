// Every refusal of the interpolation has its own code and a message that says what is wrong.

#include <gtest/gtest.h>

#include <limits>

#include "gantry/interpolation.hpp"

namespace gantry {
namespace {

InterpolationInput good(Method m, int points = 5) {
  InterpolationInput in;
  in.method = m;
  in.via_points = Eigen::MatrixXd::Random(points, 3) * 100.0;
  in.durations.assign(points - 1, 0.5);
  return in;
}

void expect_error(const InterpolationInput& in, ErrorCode code, const std::string& fragment) {
  const auto r = interpolate(in);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_NE(r.error().message.find(fragment), std::string::npos) << r.error().message;
}

TEST(InterpolationErrors, TooFewViaPointsPerMethod) {
  expect_error(good(Method::k5455, 3), ErrorCode::kTooFewViaPoints, "at least 4 via points");
  expect_error(good(Method::k545, 2), ErrorCode::kTooFewViaPoints, "at least 3 via points");
  expect_error(good(Method::k434, 2), ErrorCode::kTooFewViaPoints, "at least 3 via points");
  expect_error(good(Method::k445, 1), ErrorCode::kTooFewViaPoints, "at least 2 via points");
  EXPECT_TRUE(interpolate(good(Method::k445, 2)));
  EXPECT_TRUE(interpolate(good(Method::k434, 3)));
  EXPECT_TRUE(interpolate(good(Method::k545, 3)));
  EXPECT_TRUE(interpolate(good(Method::k5455, 4)));
}

TEST(InterpolationErrors, BadDurations) {
  for (double bad : {0.0, -0.5, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    InterpolationInput in = good(Method::k5455);
    in.durations[2] = bad;
    expect_error(in, ErrorCode::kBadDuration, "duration 3 (via point 3 to 4)");
  }
  InterpolationInput in = good(Method::k5455);
  in.durations.pop_back();
  expect_error(in, ErrorCode::kDimensionMismatch, "need 4 durations, got 3");
}

TEST(InterpolationErrors, NonFinitePositions) {
  InterpolationInput in = good(Method::k545);
  in.via_points(3, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_error(in, ErrorCode::kBadPosition, "via point 4, axis y");
  in.via_points(3, 1) = -std::numeric_limits<double>::infinity();
  expect_error(in, ErrorCode::kBadPosition, "via point 4, axis y");
}

TEST(InterpolationErrors, BoundaryValueTheMethodCannotImpose) {
  InterpolationInput in = good(Method::k545);
  in.end.jerk = {0, 0, 0};
  expect_error(in, ErrorCode::kBoundaryNotImposable, "cannot impose an end jerk");
  in = good(Method::k445);
  in.start.jerk = {0, 0, 0};
  expect_error(in, ErrorCode::kBoundaryNotImposable, "cannot impose a start jerk");
  in = good(Method::k434);
  in.end.jerk = {1, 0, 0};
  expect_error(in, ErrorCode::kBoundaryNotImposable, "only 5455 can");
  in = good(Method::k5455);
  in.end.jerk = {1, 0, 0};
  in.start.jerk = {0, 2, 0};
  EXPECT_TRUE(interpolate(in));
}

TEST(InterpolationErrors, BoundaryShapeAndValues) {
  InterpolationInput in = good(Method::k5455);
  in.start.velocity = {1.0, 2.0};
  expect_error(in, ErrorCode::kDimensionMismatch, "start velocity has 2 values for 3 axes");
  in = good(Method::k5455);
  in.end.acceleration = {0.0, std::numeric_limits<double>::quiet_NaN(), 0.0};
  expect_error(in, ErrorCode::kBadBoundary, "end acceleration of axis y is not finite");
}

TEST(InterpolationErrors, NoAxes) {
  InterpolationInput in;
  in.method = Method::k445;
  in.via_points.resize(3, 0);
  in.durations = {1.0, 1.0};
  expect_error(in, ErrorCode::kDimensionMismatch, "no axis");
}

}  // namespace
}  // namespace gantry
