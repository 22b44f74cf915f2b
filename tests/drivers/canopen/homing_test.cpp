// Homing in the drive's own mode 6 (canopen/homing.hpp) through the master, against the fake
// drives: the objects written, the mode switch confirmed both ways, bit 4 while running, the
// statusword bits, the timeout, and the return to CSP holding the drive's actual position.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <vector>

#include "rig.hpp"

namespace gantry::canopen {
namespace {

using testing::gantry_config;
using testing::Rig;
using testing::SdoWrite;

constexpr std::int64_t kMs = 1'000'000;

MasterConfig homing_config() {
  MasterConfig c = gantry_config();
  for (auto& d : c.drives) {
    d.homing.method = 19;
    d.homing.speed_to_switch = 20'000;
    d.homing.speed_to_zero = 2'000;
    d.homing.acceleration = 100'000;
    d.homing.home_offset = -500;
    d.homing.timeout_ns = 200 * kMs;
  }
  return c;
}

std::vector<Event> of_kind(const std::vector<Event>& events, EventKind kind) {
  std::vector<Event> out;
  std::copy_if(events.begin(), events.end(), std::back_inserter(out),
               [&](const Event& e) { return e.kind == kind; });
  return out;
}

struct HomingFixture : ::testing::Test {
  Rig rig{homing_config()};
  std::array<std::int32_t, 3> held_{1000, -2000, 3000};
  std::vector<Event> events;

  void SetUp() override {
    for (std::size_t i = 0; i < 3; ++i) rig.drive(i).set_actual(held_[i]);
    ASSERT_TRUE(rig.boot());
    rig.master.enable(rig.now);
    for (int i = 0; i < 50 && !rig.master.all_enabled(); ++i) rig.cycle(held_);
    ASSERT_TRUE(rig.master.all_enabled());
    rig.drain_events();
  }
  // Cycles (the caller's targets held) until drive 0's homing is over or `limit` cycles passed;
  // collects the events. Returns the cycles run.
  int run(int limit) {
    int n = 0;
    while (n < limit) {
      rig.cycle(held_);
      ++n;
      for (const Event& e : rig.drain_events()) events.push_back(e);
      if (!rig.master.homing(0).active()) break;
    }
    return n;
  }
};

TEST_F(HomingFixture, WritesTheObjectsSwitchesToModeSixAndBackToCsp) {
  const std::size_t before = rig.drive(0).writes().size();
  rig.master.home(0, rig.now);
  EXPECT_TRUE(rig.master.homing(0).active());
  run(500);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kDone)
      << rig.master.homing(0).failure_reason();
  const std::vector<SdoWrite> writes(rig.drive(0).writes().begin() + before,
                                     rig.drive(0).writes().end());
  const std::vector<SdoWrite> expected = {{0x6098, 0, 19, 1},
                                          {0x6099, 1, 20'000, 4},
                                          {0x6099, 2, 2'000, 4},
                                          {0x609A, 0, 100'000, 4},
                                          {0x607C, 0, static_cast<std::uint32_t>(-500), 4},
                                          {0x6060, 0, 6, 1},
                                          {0x6060, 0, 8, 1}};
  EXPECT_EQ(writes, expected);
  EXPECT_EQ(rig.drive(0).mode_display(), 8);
  // The other drives were not touched.
  EXPECT_EQ(rig.drive(1).mode_display(), 8);
  const auto done = of_kind(events, EventKind::kHomingDone);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0].node, 1);
  EXPECT_EQ(static_cast<std::int32_t>(done[0].code), -500);
  EXPECT_TRUE(of_kind(events, EventKind::kFollowingError).empty());
}

TEST_F(HomingFixture, BitFourRisesOnlyInModeSixAfterALowCycleAndFallsBeforeCsp) {
  rig.drive(0).controlwords_at_sync().clear();
  rig.master.home(0, rig.now);
  std::vector<std::pair<std::uint16_t, std::uint16_t>> seen;  // (controlword, mode) per SYNC
  for (int i = 0; i < 500 && rig.master.homing(0).active(); ++i) {
    rig.cycle(held_);
    seen.push_back({rig.drive(0).controlword(), rig.drive(0).mode_display()});
  }
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kDone);
  const auto first_high =
      std::find_if(seen.begin(), seen.end(), [](auto p) { return (p.first & 0x10) != 0; });
  ASSERT_NE(first_high, seen.end());
  ASSERT_NE(first_high, seen.begin());
  EXPECT_EQ(first_high->second, 6);          // only in homing mode
  EXPECT_EQ((first_high - 1)->first, 0x0F);  // a low cycle before: a rising edge
  EXPECT_EQ((first_high - 1)->second, 6);
  for (const auto& [cw, mode] : seen) {
    if (cw & 0x10) {
      EXPECT_EQ(mode, 6);
      EXPECT_EQ(cw, 0x1F);  // enable operation + start, nothing else
    }
  }
  EXPECT_EQ(seen.back().first, 0x0F);
  EXPECT_EQ(seen.back().second, 8);
}

TEST_F(HomingFixture, TargetFollowsTheActualPositionAndCspResumesWhereTheDriveStands) {
  rig.sent.clear();
  rig.master.home(0, rig.now);
  run(500);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kDone);
  // Every RPDO to node 1 during homing, and in the cycle it ended, carried the actual position
  // the master knew then, not the caller's 1000 (the caller learns of the end from the event).
  std::int32_t last_target = 0;
  for (const auto& f : rig.sent) {
    if (f.id == 0x201) last_target = can::get_i32(&f.data[2]);
  }
  EXPECT_EQ(last_target, -500);
  EXPECT_EQ(rig.master.status(0).target, -500);
  EXPECT_EQ(rig.drive(0).actual(), -500);
  // Back in CSP the caller's targets count again, from the homed position on: no jump.
  std::array<std::int32_t, 3> t = {-500, held_[1], held_[2]};
  rig.cycle(t);
  EXPECT_EQ(rig.drive(0).target(), -500);
  t[0] = -490;
  rig.cycle(t);
  EXPECT_EQ(rig.drive(0).target(), -490);
  EXPECT_EQ(rig.drive(0).actual(), -490);
}

TEST_F(HomingFixture, HomingErrorBitFailsWithTheReasonAndReturnsToCsp) {
  rig.drive(0).homing_error = true;
  rig.master.home(0, rig.now);
  run(500);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kHomingErrorBit);
  EXPECT_NE(std::string(rig.master.homing(0).failure_reason()).find("homing error"),
            std::string::npos)
      << rig.master.homing(0).failure_reason();
  const auto failed = of_kind(events, EventKind::kHomingFailed);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].code, Homing::kHomingErrorBit);
  EXPECT_TRUE(of_kind(events, EventKind::kFollowingError).empty());
  rig.cycles(20, held_);
  EXPECT_EQ(rig.drive(0).mode_display(), 8);
  EXPECT_EQ(rig.drive(0).controlword() & 0x10, 0);
}

TEST_F(HomingFixture, NotAttainedWithinTheTimeoutFailsInTime) {
  rig.drive(0).homing_never = true;
  const std::int64_t t0 = rig.now;
  rig.master.home(0, rig.now);
  run(1000);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kTimedOut);
  // Failed in the first cycle past the 200 ms timeout, not later.
  const auto failed = of_kind(events, EventKind::kHomingFailed);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_GT(failed[0].time_ns - t0, 200 * kMs);
  EXPECT_LE(failed[0].time_ns - t0, 202 * kMs);
  EXPECT_NE(std::string(rig.master.homing(0).failure_reason()).find("0.200 s"), std::string::npos)
      << rig.master.homing(0).failure_reason();
  rig.cycles(20, held_);
  EXPECT_EQ(rig.drive(0).controlword() & 0x10, 0);  // interrupted
  EXPECT_EQ(rig.drive(0).mode_display(), 8);
}

TEST_F(HomingFixture, RefusedModeIsAFailureNamingTheMode) {
  rig.drive(0).refuse_mode = true;
  rig.master.home(0, rig.now);
  run(2000);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kModeNotConfirmed);
  EXPECT_NE(std::string(rig.master.homing(0).failure_reason()).find("0x6061"), std::string::npos);
  EXPECT_EQ(rig.drive(0).controlword() & 0x10, 0);
}

TEST_F(HomingFixture, SdoAbortOfAHomingObjectFailsNamingTheObject) {
  rig.drive(0).abort_write[{0x6098, 0}] = 0x06090030;  // value range exceeded
  rig.master.home(0, rig.now);
  run(500);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kSdoFailed);
  EXPECT_NE(std::string(rig.master.homing(0).failure_reason()).find("6098"), std::string::npos)
      << rig.master.homing(0).failure_reason();
}

TEST_F(HomingFixture, DriveNotEnabledIsRefusedAtOnce) {
  rig.master.disable(rig.now);
  rig.cycles(10, held_);
  ASSERT_FALSE(rig.master.drive(0).operation_enabled());
  rig.drain_events();
  rig.master.home(0, rig.now);
  EXPECT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kLeftOperationEnabled);
  const auto failed = of_kind(rig.drain_events(), EventKind::kHomingFailed);
  EXPECT_EQ(failed.size(), 1u);
}

TEST_F(HomingFixture, QuickStopDuringHomingEndsIt) {
  rig.drive(0).homing_never = true;
  rig.master.home(0, rig.now);
  rig.cycles(30, held_);
  ASSERT_EQ(rig.master.homing(0).phase(), HomingPhase::kRunning);
  rig.master.quick_stop(rig.now);
  run(50);
  EXPECT_EQ(rig.master.homing(0).phase(), HomingPhase::kFailed);
  EXPECT_EQ(rig.master.homing(0).failure_code(), Homing::kLeftOperationEnabled);
  EXPECT_EQ(of_kind(events, EventKind::kHomingFailed).size(), 1u);
}

TEST_F(HomingFixture, RestartCancelsAndReportsOnce) {
  rig.drive(0).homing_never = true;
  rig.master.home(0, rig.now);
  rig.cycles(30, held_);
  rig.master.restart_drive(0, rig.now, rig.to_drives(), false);
  const auto failed = of_kind(rig.drain_events(), EventKind::kHomingFailed);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].code, Homing::kCancelled);
  EXPECT_NE(std::string(rig.master.homing(0).failure_reason()).find("restarted"),
            std::string::npos);
}

TEST(HomingMethods, AcceptsTheCia402Methods) {
  EXPECT_FALSE(valid_homing_method(0));
  EXPECT_TRUE(valid_homing_method(1));
  EXPECT_TRUE(valid_homing_method(35));
  EXPECT_FALSE(valid_homing_method(36));
  EXPECT_TRUE(valid_homing_method(37));
  EXPECT_FALSE(valid_homing_method(38));
  EXPECT_FALSE(valid_homing_method(-1));
}

}  // namespace
}  // namespace gantry::canopen
