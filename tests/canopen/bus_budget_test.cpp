// Bits per frame and the cyclic load of the bus, against the numbers of CANOPEN.md.
#include "gantry/canopen/bus_budget.hpp"

#include <gtest/gtest.h>

namespace gantry::canopen {
namespace {

TEST(BusBudget, FrameBitsMatchTheClassicFrameFormat) {
  EXPECT_EQ(frame_bits_nominal(8), 111);
  EXPECT_EQ(frame_bits_worst(8), 135);
  EXPECT_EQ(frame_bits_nominal(0), 47);
  EXPECT_EQ(frame_bits_worst(0), 55);
}

TEST(BusBudget, GantryCycleAtOneMegabit) {
  const BusLoad one_ms = cyclic_bus_load(3, 1000, 1'000'000);
  EXPECT_EQ(one_ms.bits_nominal, 47 + 6 * 95);
  EXPECT_EQ(one_ms.bits_worst, 55 + 6 * 115);
  EXPECT_NEAR(one_ms.load_nominal, 0.617, 1e-9);
  EXPECT_NEAR(one_ms.load_worst, 0.745, 1e-9);
  const BusLoad two_ms = cyclic_bus_load(3, 2000, 1'000'000);
  EXPECT_NEAR(two_ms.load_worst, 0.3725, 1e-9);
  const BusLoad slow = cyclic_bus_load(3, 1000, 500'000);
  EXPECT_GT(slow.load_worst, 1.0);  // 500 kbit/s cannot carry a 1 ms cycle of three drives
}

}  // namespace
}  // namespace gantry::canopen
