// Drive supplies on a schedule (gantry-sim --late / --absent / --vanish): who sends a boot-up
// when, that a node without power is deaf, and the options' refusals.
#include "gantry/sim/power_schedule.hpp"

#include <gtest/gtest.h>

#include "gantry/can/frame_sink.hpp"
#include "gantry/sim/network.hpp"

namespace gantry::sim {
namespace {

constexpr std::int64_t kMs = 1'000'000;

std::vector<DriveConfig> three() {
  std::vector<DriveConfig> v(3);
  for (int i = 0; i < 3; ++i) v[i].node_id = static_cast<std::uint8_t>(i + 1);
  return v;
}

// The nodes that sent a boot-up frame (0x700 + node, data 00) in `out`, in order.
std::vector<int> boot_ups(const can::FrameVector& out) {
  std::vector<int> nodes;
  for (const auto& f : out.frames) {
    if ((f.id & 0x780) == 0x700 && f.len == 1 && f.data[0] == 0) nodes.push_back(f.id & 0x7F);
  }
  return nodes;
}

TEST(PowerSchedule, LateAbsentAndVanishingNodesBootWhenTheirSupplySaysSo) {
  auto drives = three();
  ASSERT_TRUE(apply_power_option("--late", "3:1", &drives).is_ok());
  ASSERT_TRUE(apply_power_option("--vanish", "2:0.5:1", &drives).is_ok());
  Network net(drives);
  can::FrameVector out;
  const std::int64_t t0 = 1000 * kMs;
  net.start(t0, out);
  EXPECT_EQ(boot_ups(out), (std::vector<int>{1, 2}));
  EXPECT_FALSE(net.find(3)->powered());
  EXPECT_LE(net.next_deadline_ns(), t0 + 500 * kMs) << "the next switch is a deadline";

  out.frames.clear();
  net.advance(t0 + 600 * kMs, out);
  EXPECT_FALSE(net.find(2)->powered());
  // A node without power is deaf: an SDO request to it gets no answer.
  can::Frame sdo;
  sdo.id = 0x602;
  sdo.len = 8;
  sdo.data[0] = 0x40;
  sdo.data[1] = 0x00;
  sdo.data[2] = 0x10;
  net.handle(sdo, t0 + 601 * kMs, out);
  for (const auto& f : out.frames) EXPECT_NE(f.id, 0x582u);

  out.frames.clear();
  net.advance(t0 + 1000 * kMs, out);
  EXPECT_EQ(boot_ups(out), (std::vector<int>{3}));
  out.frames.clear();
  net.advance(t0 + 1500 * kMs, out);
  EXPECT_EQ(boot_ups(out), (std::vector<int>{2}));
  EXPECT_TRUE(net.find(2)->powered());
  // Answers again, from its defaults.
  out.frames.clear();
  net.handle(sdo, t0 + 1501 * kMs, out);
  bool answered = false;
  for (const auto& f : out.frames) answered = answered || f.id == 0x582u;
  EXPECT_TRUE(answered);
}

TEST(PowerSchedule, AnAbsentNodeNeverBoots) {
  auto drives = three();
  ASSERT_TRUE(apply_power_option("--absent", "1", &drives).is_ok());
  Network net(drives);
  can::FrameVector out;
  net.start(0, out);
  net.advance(2000 * kMs, out);
  EXPECT_EQ(boot_ups(out), (std::vector<int>{2, 3}));
  EXPECT_FALSE(net.find(1)->powered());
}

TEST(PowerSchedule, BadOptionsAreRefusedWithTheReason) {
  auto drives = three();
  auto refusal = [&](std::string_view option, std::string_view value) {
    const Status st = apply_power_option(option, value, &drives);
    EXPECT_EQ(st.code(), ErrorCode::kBadInput) << option << " " << value;
    return st.message();
  };
  EXPECT_EQ(refusal("--late", "3"), "--late: '3' is not NODE:SECONDS");
  EXPECT_EQ(refusal("--late", "9:1"), "--late: node 9 is not simulated (see --nodes)");
  EXPECT_EQ(refusal("--vanish", "2:-1"), "--vanish: '-1' is not a number of seconds (0..1e6)");
  EXPECT_EQ(refusal("--absent", "0"), "--absent: '0' is not a node id (1..127)");
}

}  // namespace
}  // namespace gantry::sim
