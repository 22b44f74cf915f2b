// Following error supervision and the master heartbeat watch.
#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

std::vector<std::uint16_t> emcy_codes(const std::vector<can::Frame>& frames, std::uint8_t id) {
  std::vector<std::uint16_t> codes;
  for (const auto& f : with_id(frames, 0x080u + id)) codes.push_back(can::get_u16(&f.data[0]));
  return codes;
}

TEST(FollowingError, BeyondTheWindowForLongerThanTheTimeoutFaults) {
  DriveConfig c = bench_config();
  c.fault_reaction_ns = kMs;
  Bench b(c);
  ASSERT_EQ(b.write(0x6065, 0, 500, 4), 0u);  // 0.5 mm
  ASSERT_EQ(b.write(0x6066, 0, 20, 2), 0u);   // 20 ms
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  b.take();
  // A 20 mm jump in one cycle: the loop cannot follow it within 20 ms.
  b.rpdo1(0x0F, 20000);
  b.sync();
  std::int64_t outside_since = -1, fault_at = -1;
  for (int i = 0; i < 1000 && fault_at < 0; ++i) {
    b.run_ns(100'000);
    if (outside_since < 0 && (b.drive.statusword() & 0x2000)) outside_since = b.now;
    if (b.drive.state() == Cia402State::kFaultReactionActive) fault_at = b.now;
  }
  ASSERT_GE(outside_since, 0) << "statusword bit 13 never set";
  ASSERT_GE(fault_at, 0) << "no fault";
  EXPECT_NEAR(static_cast<double>(fault_at - outside_since), 20.0 * kMs, 0.3 * kMs);
  const auto codes = emcy_codes(b.take(), b.id());
  ASSERT_EQ(codes.size(), 1u);
  EXPECT_EQ(codes[0], emcy::kFollowingError);
  EXPECT_EQ(b.drive.error_code(), emcy::kFollowingError);
  b.run_ms(2);
  EXPECT_EQ(b.drive.state(), Cia402State::kFault);
  EXPECT_EQ(b.read(0x1001, 0).value & 0x01, 0x01);
}

TEST(FollowingError, ShortExcursionsAndDisabledWindowDoNotFault) {
  Bench b;
  ASSERT_EQ(b.write(0x6065, 0, 500, 4), 0u);
  ASSERT_EQ(b.write(0x6066, 0, 200, 2), 0u);  // longer than the excursion lasts
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  b.rpdo1(0x0F, 2000);
  b.sync();
  b.run_ms(1000);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
  ASSERT_EQ(b.write(0x6065, 0, 0xFFFFFFFF, 4), 0u);
  ASSERT_EQ(b.write(0x6066, 0, 0, 2), 0u);
  b.rpdo1(0x0F, 100000);
  b.sync();
  b.run_ms(200);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
}

// A master that sends heartbeats every 10 ms and is watched with 50 ms.
class MasterWatch : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(b.write(0x1016, 1, (1u << 16) | 50, 4), 0u);  // master = node 1, 50 ms
    b.nmt(0x01, b.id());
  }
  void heartbeats(int n) {
    for (int i = 0; i < n; ++i) {
      b.receive(make_frame(0x701, {0x05}));
      b.run_ms(10);
    }
  }
  // Runs until the drive reacts, returns the time since the last heartbeat.
  double ms_until(Cia402State s) {
    const std::int64_t t0 = b.now - 10 * kMs;  // the last heartbeat came 10 ms ago
    for (int i = 0; i < 2000; ++i) {
      if (b.drive.state() == s) return static_cast<double>(b.now - t0) / kMs;
      b.run_ns(100'000);
    }
    return -1;
  }
  Bench b;
};

TEST_F(MasterWatch, NotArmedBeforeTheFirstHeartbeat) {
  b.enable_csp_by_sdo();
  b.run_ms(500);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
}

TEST_F(MasterWatch, LossLeadsToQuickStopWithinTheConsumerTime) {
  ASSERT_EQ(b.write(0x6007, 0, 3, 2), 0u);  // quick stop
  ASSERT_EQ(b.write(0x605A, 0, 2, 2), 0u);  // then switch on disabled
  ASSERT_EQ(b.write(0x6065, 0, 0xFFFFFFFF, 4), 0u);
  b.enable_csp_by_sdo();
  b.take();
  // Streaming at 100 mm/s; the master's heartbeat stops at 300 ms, the setpoints go on.
  std::int32_t target = 0;
  std::int64_t last_hb = 0, qs_at = -1, sod_at = -1;
  double x_at_qs = 0;
  std::vector<std::uint16_t> codes;
  for (int i = 0; i < 1000 && sod_at < 0; ++i) {
    if (i % 10 == 0 && i <= 300) {
      b.receive(make_frame(0x701, {0x05}));
      last_hb = b.now;
    }
    target += 100;
    b.rpdo1(0x0F, target);
    b.sync();
    for (int k = 0; k < 10; ++k) {
      b.run_ns(100'000);
      if (qs_at < 0 && b.drive.state() == Cia402State::kQuickStopActive) {
        qs_at = b.now;
        x_at_qs = b.drive.axis().rigid_position();
        EXPECT_EQ(b.drive.statusword() & 0x6F, 0x07);
      }
      if (sod_at < 0 && b.drive.state() == Cia402State::kSwitchOnDisabled) sod_at = b.now;
    }
    for (const auto& f : with_id(b.take(), 0x080u + b.id())) {
      codes.push_back(can::get_u16(&f.data[0]));
    }
  }
  ASSERT_GT(qs_at, 0) << "no quick stop";
  EXPECT_GT(qs_at - last_hb, 50 * kMs);
  EXPECT_LE(qs_at - last_hb, 51 * kMs);
  EXPECT_EQ(codes, std::vector<std::uint16_t>{emcy::kHeartbeat});
  // The ramp: from 100 mm/s at 2000 mm/s^2 takes 50 ms and 2.5 mm, plus the loop's lag
  // (2 zeta v / wn = 1.43 mm) that the demand starts from.
  ASSERT_GT(sod_at, 0) << "never came to rest";
  EXPECT_GT(sod_at - qs_at, 50 * kMs);
  EXPECT_LT(sod_at - qs_at, 300 * kMs);
  EXPECT_NEAR(b.drive.axis().rigid_position() - x_at_qs, 2.5 + 1.43, 0.2);
  // The setpoints still arriving did not move it.
  const double rest = b.drive.axis().rigid_position();
  b.rpdo1(0x0F, target + 50000);
  b.sync();
  b.run_ms(50);
  EXPECT_NEAR(b.drive.axis().rigid_position(), rest, 1e-3);
}

TEST_F(MasterWatch, LossWithOption6StaysInQuickStop) {
  ASSERT_EQ(b.write(0x6007, 0, 3, 2), 0u);
  ASSERT_EQ(b.write(0x605A, 0, 6, 2), 0u);
  b.enable_csp_by_sdo();
  heartbeats(3);
  EXPECT_GT(ms_until(Cia402State::kQuickStopActive), 50.0);
  b.run_ms(500);
  EXPECT_EQ(b.drive.state(), Cia402State::kQuickStopActive);
}

TEST_F(MasterWatch, LossWithOption1Faults) {
  ASSERT_EQ(b.write(0x6007, 0, 1, 2), 0u);
  b.enable_csp_by_sdo();
  heartbeats(3);
  b.take();
  EXPECT_GT(ms_until(Cia402State::kFault), 50.0);
  EXPECT_EQ(b.drive.error_code(), emcy::kHeartbeat);
  EXPECT_EQ(emcy_codes(b.take(), b.id()), std::vector<std::uint16_t>{emcy::kHeartbeat});
}

TEST_F(MasterWatch, LossWithOption0OnlyReports) {
  ASSERT_EQ(b.write(0x6007, 0, 0, 2), 0u);
  b.enable_csp_by_sdo();
  heartbeats(3);
  b.take();
  b.run_ms(100);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
  EXPECT_EQ(emcy_codes(b.take(), b.id()), std::vector<std::uint16_t>{emcy::kHeartbeat});
}

TEST_F(MasterWatch, RegularHeartbeatsKeepItRunningAndOtherNodesDoNotCount) {
  ASSERT_EQ(b.write(0x6007, 0, 3, 2), 0u);
  b.enable_csp_by_sdo();
  heartbeats(50);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
  for (int i = 0; i < 10; ++i) {
    b.receive(make_frame(0x702, {0x05}));  // another node, not the master
    b.run_ms(10);
  }
  EXPECT_NE(b.drive.state(), Cia402State::kOperationEnabled);
}

}  // namespace
}  // namespace gantry::sim::test
