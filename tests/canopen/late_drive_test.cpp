// Drives that are not there when the master starts, never come, or vanish and come back: the boot
// is retried with a back-off and at once when the drive is heard (MasterConfig::boot_retry_*),
// in virtual time, so 30 s of waiting cost milliseconds.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "canopen/cia301.hpp"
#include "rig.hpp"

namespace gantry::canopen {
namespace {

using testing::gantry_config;
using testing::Rig;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kS = 1'000'000'000;

MasterConfig with_retries() {
  MasterConfig c = gantry_config();
  c.boot_retry_initial_ns = 500 * kMs;
  c.boot_retry_max_ns = 4 * kS;
  return c;
}

// Polls (and, once the cycle runs, cycles) in 1 ms steps until `until`, collecting the events
// and the times at which the master began a boot of `node` (its first SDO request, 0x1000).
struct Record {
  std::vector<Event> events;
  std::vector<std::int64_t> boot_starts;
};

void run_until(Rig& rig, std::int64_t until, Record& run, std::uint8_t node) {
  while (rig.now < until) {
    const std::size_t before = rig.sent.size();
    if (rig.master.booted() || rig.master.cycle_running()) {
      rig.cycle();
    } else {
      rig.poll();
      rig.now += kMs;
      rig.tick_drives();
    }
    for (std::size_t i = before; i < rig.sent.size(); ++i) {
      const can::Frame& f = rig.sent[i];
      // An upload request of 0x1000:00: the first step of a boot (the SDO retry repeats it).
      if (f.id == 0x600u + node && f.data[0] == 0x40 && f.data[1] == 0x00 && f.data[2] == 0x10 &&
          (run.boot_starts.empty() || rig.now - run.boot_starts.back() > 150 * kMs)) {
        run.boot_starts.push_back(rig.now);
      }
    }
    for (const Event& e : rig.drain_events()) run.events.push_back(e);
  }
}

std::size_t count(const Record& run, EventKind kind, std::uint8_t node) {
  return static_cast<std::size_t>(std::count_if(run.events.begin(), run.events.end(), [&](auto& e) {
    return e.kind == kind && e.node == node;
  }));
}

TEST(LateDrives, ADriveThatAppears30sLaterIsBootedWhenItSendsItsBootUp) {
  Rig rig(with_retries());
  rig.drive(2).off = true;
  rig.start();
  Record run;
  run_until(rig, 30 * kS, run, 3);

  EXPECT_FALSE(rig.master.booted());
  EXPECT_FALSE(rig.master.boot_failed()) << "a drive that is not there yet is no failure";
  EXPECT_TRUE(rig.master.configured(0));
  EXPECT_TRUE(rig.master.configured(1));
  EXPECT_FALSE(rig.master.configured(2));
  EXPECT_TRUE(rig.master.status(2).missing);
  EXPECT_EQ(count(run, EventKind::kBootFailed, 3), 0u);
  // Reported once, naming the object the SDO timed out on and the first wait.
  ASSERT_EQ(count(run, EventKind::kNodeMissing, 3), 1u);
  const auto missing = *std::find_if(run.events.begin(), run.events.end(),
                                     [](auto& e) { return e.kind == EventKind::kNodeMissing; });
  EXPECT_EQ(missing.detail, std::uint32_t{od::kDeviceType} << 8);
  EXPECT_EQ(missing.code, 500u);
  // Tried again with a back-off that doubles up to 4 s: 0, ~0.7, ~1.9, ~4.1, ~8.3, then every
  // ~4.2 s (the wait plus the 200 ms the SDO takes to time out).
  ASSERT_GE(run.boot_starts.size(), 8u);
  EXPECT_LE(run.boot_starts.size(), 12u);
  for (std::size_t i = 1; i < run.boot_starts.size(); ++i) {
    const std::int64_t gap = run.boot_starts[i] - run.boot_starts[i - 1];
    EXPECT_GE(gap, 500 * kMs) << i;
    EXPECT_LE(gap, 4 * kS + 300 * kMs) << i;
    if (i >= 2) {
      const std::int64_t before = run.boot_starts[i - 1] - run.boot_starts[i - 2];
      EXPECT_GE(gap, std::min<std::int64_t>(4 * kS, before)) << "the wait shrank at " << i;
    }
  }
  // The SYNC waits for every drive: nothing cyclic while one is missing at the start.
  EXPECT_FALSE(rig.master.cycle_running());

  // Powered now: its boot-up starts the boot at once, not at the end of the back-off.
  const std::int64_t on = rig.now;
  rig.drive(2).power_on(rig.to_master());
  rig.deliver();
  run_until(rig, on + 1 * kS, run, 3);
  EXPECT_TRUE(rig.master.booted());
  EXPECT_TRUE(rig.master.configured(2));
  EXPECT_FALSE(rig.master.status(2).missing);
  ASSERT_FALSE(run.boot_starts.empty());
  EXPECT_LE(run.boot_starts.back() - on, 2 * kMs) << "the boot-up did not start the boot";
  EXPECT_EQ(count(run, EventKind::kBootDone, 3), 1u);
  EXPECT_EQ(count(run, EventKind::kHeartbeatBootTimeout, 3), 0u)
      << "a missing drive's heartbeat is not watched";
  EXPECT_TRUE(rig.master.cycle_running());
}

TEST(LateDrives, ADriveThatNeverAppearsIsRetriedForeverAndNeverFails) {
  Rig rig(with_retries());
  rig.drive(0).off = true;
  rig.start();
  Record run;
  run_until(rig, 60 * kS, run, 1);
  EXPECT_FALSE(rig.master.booted());
  EXPECT_FALSE(rig.master.boot_failed());
  EXPECT_TRUE(rig.master.status(0).missing);
  EXPECT_FALSE(rig.master.configured(0));
  EXPECT_TRUE(rig.master.configured(1));
  EXPECT_EQ(count(run, EventKind::kNodeMissing, 1), 1u) << "once per change, not per retry";
  EXPECT_EQ(count(run, EventKind::kBootFailed, 1), 0u);
  EXPECT_EQ(count(run, EventKind::kHeartbeatBootTimeout, 1), 0u);
  ASSERT_GE(run.boot_starts.size(), 15u);
  const std::int64_t last_gap =
      run.boot_starts.back() - run.boot_starts[run.boot_starts.size() - 2];
  EXPECT_GE(last_gap, 4 * kS);
  EXPECT_LE(last_gap, 4 * kS + 300 * kMs);
}

TEST(LateDrives, WithoutRetriesABootThatTimesOutFailsAsBefore) {
  Rig rig(gantry_config());
  rig.drive(1).off = true;
  rig.start();
  Record run;
  run_until(rig, 2 * kS, run, 2);
  EXPECT_TRUE(rig.master.boot_failed());
  EXPECT_FALSE(rig.master.status(1).missing);
  EXPECT_EQ(count(run, EventKind::kBootFailed, 2), 1u);
  EXPECT_EQ(count(run, EventKind::kNodeMissing, 2), 0u);
}

TEST(LateDrives, ADriveThatVanishesIsMissingAndBootedAgainWhenItReturns) {
  Rig rig(with_retries());
  rig.start();
  Record run;
  run_until(rig, 1 * kS, run, 2);
  ASSERT_TRUE(rig.master.booted());
  ASSERT_TRUE(rig.master.cycle_running());

  rig.drive(1).off = true;  // power gone: silent
  run_until(rig, 2 * kS, run, 2);
  EXPECT_EQ(count(run, EventKind::kHeartbeatLost, 2), 1u);
  ASSERT_EQ(count(run, EventKind::kNodeMissing, 2), 1u);
  for (const Event& e : run.events) {
    if (e.kind == EventKind::kNodeMissing) {
      EXPECT_EQ(e.detail, 0u) << "heartbeat, not an SDO";
    }
  }
  EXPECT_FALSE(rig.master.booted());
  EXPECT_FALSE(rig.master.configured(1));
  EXPECT_TRUE(rig.master.status(1).missing);
  EXPECT_FALSE(rig.master.status(1).feedback_fresh);
  // The others are still cycled: SYNC and their RPDOs go on, none for the missing one.
  EXPECT_TRUE(rig.master.cycle_running());
  const std::size_t from = rig.sent.size();
  rig.cycles(5);
  int rpdo_1 = 0, rpdo_2 = 0;
  for (std::size_t i = from; i < rig.sent.size(); ++i) {
    rpdo_1 += rig.sent[i].id == 0x201;
    rpdo_2 += rig.sent[i].id == 0x202;
  }
  EXPECT_EQ(rpdo_1, 5);
  EXPECT_EQ(rpdo_2, 0);

  const std::int64_t on = rig.now + 3 * kS;
  run_until(rig, on, run, 2);
  rig.drive(1).power_on(rig.to_master());
  rig.deliver();
  run_until(rig, on + 1 * kS, run, 2);
  EXPECT_TRUE(rig.master.booted());
  EXPECT_TRUE(rig.master.configured(1));
  EXPECT_FALSE(rig.master.status(1).missing);
  EXPECT_EQ(count(run, EventKind::kBootDone, 2), 2u);
  EXPECT_EQ(count(run, EventKind::kNodeMissing, 2), 1u);
}

TEST(LateDrives, ARebootedDriveIsBootedAgainWithoutARequest) {
  Rig rig(with_retries());
  rig.start();
  Record run;
  run_until(rig, 1 * kS, run, 3);
  ASSERT_TRUE(rig.master.booted());
  rig.drive(2).power_on(rig.to_master());  // a power glitch: boot-up, defaults again
  rig.deliver();
  EXPECT_FALSE(rig.master.configured(2)) << "its configuration is gone";
  run_until(rig, 2 * kS, run, 3);
  EXPECT_TRUE(rig.master.configured(2));
  EXPECT_EQ(count(run, EventKind::kNodeRebooted, 3), 1u);
  EXPECT_EQ(count(run, EventKind::kBootDone, 3), 2u);
  EXPECT_EQ(count(run, EventKind::kNodeMissing, 3), 0u);
}

TEST(LateDrives, AReturningDriveThatRefusesItsBootIsRetriedOnTheBackOffOnly) {
  Rig rig(with_retries());
  rig.drive(2).off = true;
  rig.start();
  Record run;
  run_until(rig, 1 * kS, run, 3);
  rig.drive(2).refuse_mode = true;  // answers, but never shows CSP in 0x6061
  rig.drive(2).power_on(rig.to_master());
  rig.deliver();
  const std::size_t before = run.boot_starts.size();
  run_until(rig, 11 * kS, run, 3);
  EXPECT_FALSE(rig.master.configured(2));
  EXPECT_GE(count(run, EventKind::kBootFailed, 3), 1u) << "the refusal is reported";
  // Not back to back: about every 4 s once the wait has doubled up (0.5 + 1 + 2 + 4 + 4).
  const std::size_t boots = run.boot_starts.size() - before;
  EXPECT_GE(boots, 2u);
  EXPECT_LE(boots, 8u);
}

}  // namespace
}  // namespace gantry::canopen
