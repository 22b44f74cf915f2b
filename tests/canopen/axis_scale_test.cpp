// mm <-> counts per axis: scale, sign, offset, rounding, int32 range.
#include "gantry/canopen/axis_scale.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gantry::canopen {
namespace {

TEST(AxisScale, ScaleSignOffset) {
  AxisScale s{1000.0, -1, 500};
  EXPECT_EQ(s.to_counts(0.0), 500);
  EXPECT_EQ(s.to_counts(1.0), -500);
  EXPECT_EQ(s.to_counts(-2.5), 3000);
  EXPECT_DOUBLE_EQ(s.to_mm(-500), 1.0);
  EXPECT_DOUBLE_EQ(s.to_mm(3000), -2.5);
}

TEST(AxisScale, RoundsToNearest) {
  AxisScale s{10.0, 1, 0};
  EXPECT_EQ(s.to_counts(0.14), 1);
  EXPECT_EQ(s.to_counts(0.16), 2);
  EXPECT_EQ(s.to_counts(-0.14), -1);
  EXPECT_EQ(s.to_counts(-0.16), -2);
  EXPECT_EQ(s.to_counts(0.25), 3);  // halves away from zero
  EXPECT_EQ(s.to_counts(-0.25), -3);
}

TEST(AxisScale, RangeCheckAgainstInt32) {
  AxisScale s{1.0, 1, 0};
  EXPECT_EQ(s.to_counts(2147483647.0), 2147483647);
  EXPECT_FALSE(s.to_counts(2147483648.0));
  EXPECT_EQ(s.to_counts(-2147483648.0), std::numeric_limits<std::int32_t>::min());
  EXPECT_FALSE(s.to_counts(-2147483649.0));
  AxisScale offset{1.0, 1, 2147483000};
  EXPECT_FALSE(offset.to_counts(1000.0));  // the offset pushes it over
  EXPECT_FALSE(s.to_counts(std::nan("")));
  EXPECT_FALSE(s.to_counts(std::numeric_limits<double>::infinity()));
}

TEST(AxisScale, InvalidScaleRefuses) {
  EXPECT_FALSE((AxisScale{0.0, 1, 0}.to_counts(1.0)));
  EXPECT_FALSE((AxisScale{-5.0, 1, 0}.to_counts(1.0)));
  EXPECT_FALSE((AxisScale{5.0, 2, 0}.to_counts(1.0)));
  EXPECT_TRUE((AxisScale{5.0, -1, 0}.valid()));
}

TEST(AxisScale, RoundTripWithinHalfACount) {
  AxisScale s{8192.0 / 5.0, 1, -1234};  // 8192 counts per 5 mm of lead
  for (double mm = -300.0; mm <= 300.0; mm += 0.37) {
    auto c = s.to_counts(mm);
    ASSERT_TRUE(c);
    EXPECT_NEAR(s.to_mm(*c), mm, 0.5 / s.counts_per_mm + 1e-12);
  }
}

}  // namespace
}  // namespace gantry::canopen
