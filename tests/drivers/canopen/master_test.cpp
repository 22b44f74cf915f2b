// The master with three fake drives: boot, frame order per cycle, enable with seeded targets,
// streaming, and the supervision paths (TPDO silence, heartbeat loss, EMCY/fault, reboot, late
// cycles, target steps, bus-off).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <vector>

#include "rig.hpp"

namespace gantry::canopen {
namespace {

using testing::gantry_config;
using testing::Rig;

constexpr std::int64_t kMs = 1'000'000;

bool has_event(const std::vector<Event>& events, EventKind kind, std::uint8_t node) {
  return std::any_of(events.begin(), events.end(),
                     [&](const Event& e) { return e.kind == kind && e.node == node; });
}

struct MasterFixture : ::testing::Test {
  Rig rig{gantry_config()};
  void SetUp() override {
    rig.drive(0).set_actual(1000);
    rig.drive(1).set_actual(-2000);
    rig.drive(2).set_actual(3000);
    ASSERT_TRUE(rig.boot()) << rig.master.boot(0).progress() << " / "
                            << rig.master.boot(1).progress() << " / "
                            << rig.master.boot(2).progress();
  }
  // Cycles until every drive is in operation enabled (or the limit).
  bool enable(int limit = 50) {
    rig.master.enable(rig.now);
    for (int i = 0; i < limit; ++i) {
      rig.cycle(held_);
      if (rig.master.all_enabled()) return true;
    }
    return false;
  }
  std::array<std::int32_t, 3> held_{1000, -2000, 3000};
};

TEST(MasterConfigCheck, RejectsInconsistentConfigurations) {
  auto c = gantry_config();
  const Status usable = validate(c);
  EXPECT_TRUE(usable) << usable.message();
  EXPECT_EQ(usable.message(), "");
  // Every refusal is kBadInput with a message that says which value is wrong.
  const auto refusal = [](const MasterConfig& bad) {
    const Status s = validate(bad);
    EXPECT_FALSE(s);
    EXPECT_EQ(s.code(), ErrorCode::kBadInput);
    return s.message();
  };
  auto dup = c;
  dup.drives[1].node_id = 1;
  EXPECT_EQ(refusal(dup), "drive node id 1 used twice");
  auto clash = c;
  clash.drives[0].node_id = 0x7F;
  EXPECT_EQ(refusal(clash), "drive node id 127 equals the master's");
  auto period = c;
  period.cycle_period_us = 1001;
  EXPECT_NE(refusal(period).find("0x60C2"), std::string::npos);
  auto hb = c;
  hb.drives[2].master_heartbeat_timeout_ms = 100;  // equals the master heartbeat period
  EXPECT_NE(refusal(hb).find("0x1016"), std::string::npos);
  auto counter = c;
  counter.sync_counter_overflow = 1;
  EXPECT_EQ(refusal(counter), "SYNC counter overflow must be 0 or 2..240");
}

TEST_F(MasterFixture, BootStartsEveryDriveAndReportsIt) {
  auto events = rig.drain_events();
  for (std::uint8_t n = 1; n <= 3; ++n) EXPECT_TRUE(has_event(events, EventKind::kBootDone, n));
  for (auto& d : rig.drives) EXPECT_EQ(d->nmt(), 0x05);
  EXPECT_EQ(rig.master.status(0).boot, BootPhase::kDone);
}

TEST_F(MasterFixture, EachCycleIsThreeRpdosThenSync) {
  rig.sent.clear();
  rig.cycle(held_);  // first cycle: no feedback yet, so no RPDO, only SYNC
  rig.sent.clear();
  const CycleReport r = rig.cycle(held_);
  EXPECT_TRUE(r.sent);
  EXPECT_EQ(r.rpdos, 3);
  std::vector<std::uint32_t> ids;
  for (const auto& f : rig.sent) {
    if (f.id != 0x77F) ids.push_back(f.id);  // the master heartbeat may fall into any cycle
  }
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x201, 0x202, 0x203, 0x080}));
}

TEST_F(MasterFixture, NoRpdoBeforeTheFirstActualPosition) {
  rig.sent.clear();
  rig.cycle(held_);
  for (const auto& f : rig.sent) EXPECT_FALSE(f.id >= 0x201 && f.id <= 0x203) << f.id;
}

TEST_F(MasterFixture, EnableSeedsEveryTargetFromTheActualPosition) {
  // Whatever the caller passes before the drives are enabled must not reach them.
  held_ = {0, 0, 0};
  rig.sent.clear();
  ASSERT_TRUE(enable());
  const std::int32_t actual[] = {1000, -2000, 3000};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(rig.drive(i).enables(), 1);
    EXPECT_EQ(rig.drive(i).target_at_enable(), actual[i]) << i;
    EXPECT_EQ(rig.drive(i).actual_at_enable(), actual[i]) << i;
  }
  // And no RPDO up to the enabling one carried anything but the actual position.
  for (const auto& f : rig.sent) {
    if (f.id < 0x201 || f.id > 0x203) continue;
    const std::int32_t target = can::get_i32(&f.data[2]);
    EXPECT_EQ(target, actual[f.id - 0x201]) << "controlword " << can::get_u16(&f.data[0]);
    if (can::get_u16(&f.data[0]) == 0x0F) break;
  }
}

TEST_F(MasterFixture, EnableGoesThroughShutdownSwitchOnEnable) {
  ASSERT_TRUE(enable());
  auto& log = rig.drive(0).controlwords_at_sync();
  std::vector<std::uint16_t> distinct;
  for (auto cw : log) {
    // Leading zeros: SYNCs before the first RPDO, the drive's power-on controlword.
    if (distinct.empty() && cw == 0) continue;
    if (distinct.empty() || distinct.back() != cw) distinct.push_back(cw);
  }
  EXPECT_EQ(distinct, (std::vector<std::uint16_t>{0x06, 0x07, 0x0F}));
}

TEST_F(MasterFixture, StreamsTargetsOnceEnabled) {
  ASSERT_TRUE(enable());
  std::array<std::int32_t, 3> t = held_;
  for (int k = 0; k < 100; ++k) {
    for (auto& v : t) v += 10;
    rig.cycle(t);
  }
  EXPECT_EQ(rig.drive(0).target(), 1000 + 1000);
  EXPECT_EQ(rig.drive(1).target(), -2000 + 1000);
  EXPECT_EQ(rig.master.status(2).position_actual, 3000 + 1000);
  EXPECT_EQ(rig.master.status(2).target, 3000 + 1000);
  EXPECT_TRUE(rig.master.status(2).feedback_fresh);
}

TEST_F(MasterFixture, TargetStepLargerThanTheLimitIsRefused) {
  auto c = gantry_config();
  c.drives[0].max_target_step_counts = 100;  // per drive (the daemon: v_max x cycle x 1.5)
  Rig limited(c);
  limited.drive(0).set_actual(500);
  ASSERT_TRUE(limited.boot());
  limited.master.enable(limited.now);
  std::array<std::int32_t, 3> t{500, 0, 0};
  for (int i = 0; i < 20 && !limited.master.all_enabled(); ++i) limited.cycle(t);
  ASSERT_TRUE(limited.master.all_enabled());
  limited.drain_events();
  t[0] = 5000;
  t[1] = 4000;  // drive 2 has no limit of its own, nor the master
  limited.cycle(t);
  EXPECT_EQ(limited.drive(0).target(), 500);
  EXPECT_EQ(limited.drive(1).target(), 4000);
  const auto events = limited.drain_events();
  EXPECT_TRUE(has_event(events, EventKind::kTargetRejected, 1));
  EXPECT_FALSE(has_event(events, EventKind::kTargetRejected, 2));
  for (const auto& e : events) {
    if (e.kind == EventKind::kTargetRejected) {
      EXPECT_EQ(e.detail, 4500u) << "the step refused";
    }
  }
  t[0] = 560;
  limited.cycle(t);
  EXPECT_EQ(limited.drive(0).target(), 560);
}

TEST_F(MasterFixture, TpdoSilenceAfterTheConfiguredMissedCycles) {
  ASSERT_TRUE(enable());
  rig.drain_events();
  rig.drive(1).mute_tpdo = true;
  rig.cycle(held_);  // SYNC k: drive 2 stays silent
  rig.cycle(held_);  // 1 missed
  rig.cycle(held_);  // 2 missed
  EXPECT_FALSE(has_event(rig.drain_events(), EventKind::kTpdoSilence, 2));
  rig.cycle(held_);  // 3 missed = max_missed_tpdo
  auto events = rig.drain_events();
  EXPECT_TRUE(has_event(events, EventKind::kTpdoSilence, 2));
  EXPECT_FALSE(has_event(events, EventKind::kTpdoSilence, 1));
  EXPECT_FALSE(rig.master.status(1).feedback_fresh);
  EXPECT_EQ(rig.master.status(1).state, Cia402State::kUnknown);  // stale state is not trusted
  // No RPDO for a drive whose actual position is unknown.
  rig.sent.clear();
  rig.cycle(held_);
  for (const auto& f : rig.sent) EXPECT_NE(f.id, 0x202u);
  rig.drive(1).mute_tpdo = false;
  rig.cycle(held_);
  EXPECT_TRUE(has_event(rig.drain_events(), EventKind::kTpdoRecovered, 2));
  EXPECT_TRUE(rig.master.status(1).feedback_fresh);
}

TEST_F(MasterFixture, HeartbeatLossIsReported) {
  rig.heartbeats = false;
  rig.cycles(400, held_);
  auto events = rig.drain_events();
  for (std::uint8_t n = 1; n <= 3; ++n)
    EXPECT_TRUE(has_event(events, EventKind::kHeartbeatLost, n));
  EXPECT_EQ(rig.master.status(0).heartbeat, HeartbeatStatus::kLost);
}

TEST_F(MasterFixture, MasterHeartbeatGoesOutOnItsPeriod) {
  rig.sent.clear();
  rig.cycles(1000, held_);  // one second
  const auto n = std::count_if(rig.sent.begin(), rig.sent.end(),
                               [](const can::Frame& f) { return f.id == 0x77F; });
  EXPECT_GE(n, 10);
  EXPECT_LE(n, 11);
}

TEST_F(MasterFixture, EmcyAndFaultThenFaultReset) {
  ASSERT_TRUE(enable());
  rig.drain_events();
  rig.drive(2).inject_fault(rig.to_master());
  rig.deliver();
  rig.cycle(held_);
  auto events = rig.drain_events();
  EXPECT_TRUE(has_event(events, EventKind::kEmcy, 3));
  EXPECT_TRUE(has_event(events, EventKind::kDriveFault, 3));
  ASSERT_TRUE(rig.master.emcy(2).last());
  EXPECT_EQ(rig.master.emcy(2).last()->error_code, 0x8611);
  EXPECT_EQ(rig.master.status(2).state, Cia402State::kFault);

  rig.master.fault_reset(rig.now);
  for (int i = 0; i < 10; ++i) rig.cycle(held_);
  EXPECT_EQ(rig.master.status(2).state, Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(rig.master.drive(2).request_status(), RequestStatus::kDone);
  ASSERT_TRUE(enable());  // and it can be enabled again
}

TEST_F(MasterFixture, RebootIsDetectedAndBootRunsAgain) {
  ASSERT_TRUE(enable());
  rig.cycles(5, held_);
  rig.drain_events();
  rig.drive(0).boot_up(rig.to_master());
  rig.deliver();
  auto events = rig.drain_events();
  EXPECT_TRUE(has_event(events, EventKind::kNodeRebooted, 1));
  EXPECT_TRUE(rig.master.status(0).lost);
  rig.sent.clear();
  rig.cycle(held_);
  for (const auto& f : rig.sent) EXPECT_NE(f.id, 0x201u);  // no RPDO to an unconfigured drive

  rig.master.restart_drive(0, rig.now, rig.to_drives(), false);
  for (int i = 0; i < 2000 && !rig.master.booted(); ++i) {
    rig.now += kMs;
    rig.poll();
  }
  EXPECT_TRUE(rig.master.booted());
  EXPECT_FALSE(rig.master.status(0).lost);
}

TEST_F(MasterFixture, RestartWithResetCommunicationIsNotAReboot) {
  rig.cycles(5, held_);
  rig.drain_events();
  rig.sent.clear();
  rig.master.restart_drive(2, rig.now, rig.to_drives(), true);
  rig.deliver();  // the fake answers reset communication with a boot-up
  ASSERT_FALSE(rig.sent.empty());
  EXPECT_EQ(rig.sent[0].id, 0x000u);
  EXPECT_EQ(rig.sent[0].data[0], 0x82);
  EXPECT_EQ(rig.sent[0].data[1], 3);
  for (int i = 0; i < 2000 && !rig.master.booted(); ++i) {
    rig.now += kMs;
    rig.poll();
  }
  EXPECT_TRUE(rig.master.booted());
  auto events = rig.drain_events();
  EXPECT_FALSE(has_event(events, EventKind::kNodeRebooted, 3));
  EXPECT_TRUE(has_event(events, EventKind::kBootDone, 3));
}

TEST_F(MasterFixture, LateCycleSkipsPeriodsAndSaysSo) {
  rig.cycle(held_);
  rig.drain_events();
  const std::int64_t deadline = rig.master.next_cycle_deadline();
  can::FrameBuffer<16> out;
  const CycleReport r = rig.master.cycle(deadline + 2 * kMs + kMs / 2, held_, out);
  EXPECT_TRUE(r.sent);
  EXPECT_EQ(r.missed_periods, 2u);
  EXPECT_EQ(rig.master.next_cycle_deadline(), deadline + 3 * kMs);
  auto events = rig.drain_events();
  ASSERT_FALSE(events.empty());
  EXPECT_TRUE(has_event(events, EventKind::kSyncMissed, 0));
  // Early call: nothing.
  can::FrameBuffer<16> early;
  EXPECT_FALSE(rig.master.cycle(deadline + 3 * kMs - 1, held_, early).sent);
  EXPECT_TRUE(early.empty());
}

TEST_F(MasterFixture, BusOffStopsTheCycleAndMarksDrivesLost) {
  ASSERT_TRUE(enable());
  rig.master.on_bus_off(rig.now);
  EXPECT_FALSE(rig.master.cycle_running());
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(rig.master.status(i).lost);
    EXPECT_FALSE(rig.master.status(i).feedback_fresh);
  }
  EXPECT_FALSE(rig.master.all_enabled());
  EXPECT_TRUE(has_event(rig.drain_events(), EventKind::kBusOff, 0)) << "bus-off raised nothing";
  // The cycle stays stopped: no SYNC (and no RPDO) until the lost drives are booted again, so
  // the drives are not driven by a master that no longer knows where they are.
  rig.to_drives().clear();
  for (int i = 0; i < 5; ++i) {
    rig.now += kMs;
    EXPECT_FALSE(rig.master.cycle(rig.now, held_, rig.to_drives()).sent);
  }
  EXPECT_FALSE(rig.master.cycle_running());
  for (const auto& f : rig.to_drives().frames()) EXPECT_NE(f.id, 0x080u) << "SYNC after bus-off";
  rig.master.restart_drive(0, rig.now, rig.to_drives(), true);
  rig.now += kMs;
  EXPECT_TRUE(rig.master.cycle(rig.now, held_, rig.to_drives()).sent) << "no SYNC after restart";
}

TEST(MasterBoot, FailedDriveIsReportedWithItsStep) {
  Rig rig(gantry_config());
  rig.drive(1).abort_write[{0x6065, 0}] = 0x06090030;
  EXPECT_FALSE(rig.boot());
  EXPECT_TRUE(rig.master.boot_failed());
  Event failed{};
  bool found = false;
  while (auto e = rig.master.pop_event()) {
    if (e->kind == EventKind::kBootFailed) {
      failed = *e;
      found = true;
    }
  }
  ASSERT_TRUE(found);
  EXPECT_EQ(failed.node, 2);
  EXPECT_EQ(failed.code, 0x06090030u);
  const std::string why = rig.master.boot(1).failure();
  EXPECT_NE(why.find("following error window"), std::string::npos) << why;
  EXPECT_NE(why.find("value range of parameter exceeded"), std::string::npos) << why;
}

TEST(MasterBoot, DriveThatNeverAnswersTimesOutItsHeartbeatAndBoot) {
  auto c = gantry_config({1});
  Rig rig(c);
  rig.drive(0).ignore_sdo = 1'000'000;
  rig.heartbeats = false;
  rig.master.start(0);
  for (int i = 0; i < 2500; ++i) {
    rig.now += kMs;
    rig.poll();
  }
  auto events = rig.drain_events();
  EXPECT_TRUE(has_event(events, EventKind::kHeartbeatBootTimeout, 1));
  EXPECT_TRUE(has_event(events, EventKind::kBootFailed, 1));
}

TEST(MasterSync, CounterIsCarriedWhenConfigured) {
  auto c = gantry_config({1});
  c.sync_counter_overflow = 4;
  Rig rig(c);
  ASSERT_TRUE(rig.boot());
  rig.sent.clear();
  rig.cycles(6);
  std::vector<int> counters;
  for (const auto& f : rig.sent) {
    if (f.id == 0x080) counters.push_back(f.len == 1 ? f.data[0] : -1);
  }
  EXPECT_EQ(counters, (std::vector<int>{1, 2, 3, 4, 1, 2}));
}

}  // namespace
}  // namespace gantry::canopen
