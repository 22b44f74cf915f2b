// Drives that are not there when the master starts, never come, or vanish and come back: the boot
// is retried with a back-off and at once when the drive is heard (MasterConfig::boot_retry_*),
// in virtual time, so 30 s of waiting cost milliseconds.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "gantry/canopen/cia301.hpp"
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

// The rig with the master started, the events it reported and the times at which it began a
// boot of the watched node (its first SDO request, 0x1000).
struct Watch {
  Watch(const MasterConfig& config, std::uint8_t watched, int silent_drive = -1)
      : rig(config), node(watched) {
    if (silent_drive >= 0) rig.drive(silent_drive).off = true;
    rig.start();
  }

  // Polls (and, once the cycle runs, cycles) in 1 ms steps until `until`.
  void run_until(std::int64_t until) {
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
            (boot_starts.empty() || rig.now - boot_starts.back() > 150 * kMs)) {
          boot_starts.push_back(rig.now);
        }
      }
      for (const Event& e : rig.drain_events()) events.push_back(e);
    }
  }

  // Power to drive `index` (0-based): its boot-up frame reaches the master.
  void power_on(int index) {
    rig.drive(index).power_on(rig.to_master());
    rig.deliver();
  }

  // Events of `kind` for the watched node.
  std::size_t count(EventKind kind) const {
    return static_cast<std::size_t>(std::count_if(
        events.begin(), events.end(), [&](auto& e) { return e.kind == kind && e.node == node; }));
  }

  Rig rig;
  std::uint8_t node;
  std::vector<Event> events;
  std::vector<std::int64_t> boot_starts;
};

TEST(LateDrives, ADriveThatAppears30sLaterIsBootedWhenItSendsItsBootUp) {
  Watch w(with_retries(), 3, 2);
  w.run_until(30 * kS);

  EXPECT_FALSE(w.rig.master.booted());
  EXPECT_FALSE(w.rig.master.boot_failed()) << "a drive that is not there yet is no failure";
  EXPECT_TRUE(w.rig.master.configured(0));
  EXPECT_TRUE(w.rig.master.configured(1));
  EXPECT_FALSE(w.rig.master.configured(2));
  EXPECT_TRUE(w.rig.master.status(2).missing);
  EXPECT_EQ(w.count(EventKind::kBootFailed), 0u);
  // Reported once, naming the object the SDO timed out on and the first wait.
  ASSERT_EQ(w.count(EventKind::kNodeMissing), 1u);
  const auto missing = *std::find_if(w.events.begin(), w.events.end(),
                                     [](auto& e) { return e.kind == EventKind::kNodeMissing; });
  EXPECT_EQ(missing.detail, std::uint32_t{od::kDeviceType} << 8);
  EXPECT_EQ(missing.code, 500u);
  // Tried again with a back-off that doubles up to 4 s: 0, ~0.7, ~1.9, ~4.1, ~8.3, then every
  // ~4.2 s (the wait plus the 200 ms the SDO takes to time out).
  ASSERT_GE(w.boot_starts.size(), 8u);
  EXPECT_LE(w.boot_starts.size(), 12u);
  for (std::size_t i = 1; i < w.boot_starts.size(); ++i) {
    const std::int64_t gap = w.boot_starts[i] - w.boot_starts[i - 1];
    EXPECT_GE(gap, 500 * kMs) << i;
    EXPECT_LE(gap, 4 * kS + 300 * kMs) << i;
    if (i >= 2) {
      const std::int64_t before = w.boot_starts[i - 1] - w.boot_starts[i - 2];
      EXPECT_GE(gap, std::min<std::int64_t>(4 * kS, before)) << "the wait shrank at " << i;
    }
  }
  // The SYNC waits for every drive: nothing cyclic while one is missing at the start.
  EXPECT_FALSE(w.rig.master.cycle_running());

  // Powered now: its boot-up starts the boot at once, not at the end of the back-off.
  const std::int64_t on = w.rig.now;
  w.power_on(2);
  w.run_until(on + 1 * kS);
  EXPECT_TRUE(w.rig.master.booted());
  EXPECT_TRUE(w.rig.master.configured(2));
  EXPECT_FALSE(w.rig.master.status(2).missing);
  ASSERT_FALSE(w.boot_starts.empty());
  EXPECT_LE(w.boot_starts.back() - on, 2 * kMs) << "the boot-up did not start the boot";
  EXPECT_EQ(w.count(EventKind::kBootDone), 1u);
  EXPECT_EQ(w.count(EventKind::kHeartbeatBootTimeout), 0u)
      << "a missing drive's heartbeat is not watched";
  EXPECT_TRUE(w.rig.master.cycle_running());
}

TEST(LateDrives, ADriveThatNeverAppearsIsRetriedForeverAndNeverFails) {
  Watch w(with_retries(), 1, 0);
  w.run_until(60 * kS);
  EXPECT_FALSE(w.rig.master.booted());
  EXPECT_FALSE(w.rig.master.boot_failed());
  EXPECT_TRUE(w.rig.master.status(0).missing);
  EXPECT_FALSE(w.rig.master.configured(0));
  EXPECT_TRUE(w.rig.master.configured(1));
  EXPECT_EQ(w.count(EventKind::kNodeMissing), 1u) << "once per change, not per retry";
  EXPECT_EQ(w.count(EventKind::kBootFailed), 0u);
  EXPECT_EQ(w.count(EventKind::kHeartbeatBootTimeout), 0u);
  ASSERT_GE(w.boot_starts.size(), 15u);
  const std::int64_t last_gap = w.boot_starts.back() - w.boot_starts[w.boot_starts.size() - 2];
  EXPECT_GE(last_gap, 4 * kS);
  EXPECT_LE(last_gap, 4 * kS + 300 * kMs);
}

TEST(LateDrives, WithoutRetriesABootThatTimesOutFailsAsBefore) {
  Watch w(gantry_config(), 2, 1);
  w.run_until(2 * kS);
  EXPECT_TRUE(w.rig.master.boot_failed());
  EXPECT_FALSE(w.rig.master.status(1).missing);
  EXPECT_EQ(w.count(EventKind::kBootFailed), 1u);
  EXPECT_EQ(w.count(EventKind::kNodeMissing), 0u);
}

TEST(LateDrives, ADriveThatVanishesIsMissingAndBootedAgainWhenItReturns) {
  Watch w(with_retries(), 2);
  w.run_until(1 * kS);
  ASSERT_TRUE(w.rig.master.booted());
  ASSERT_TRUE(w.rig.master.cycle_running());

  w.rig.drive(1).off = true;  // power gone: silent
  w.run_until(2 * kS);
  EXPECT_EQ(w.count(EventKind::kHeartbeatLost), 1u);
  ASSERT_EQ(w.count(EventKind::kNodeMissing), 1u);
  for (const Event& e : w.events) {
    if (e.kind == EventKind::kNodeMissing) {
      EXPECT_EQ(e.detail, 0u) << "heartbeat, not an SDO";
    }
  }
  EXPECT_FALSE(w.rig.master.booted());
  EXPECT_FALSE(w.rig.master.configured(1));
  EXPECT_TRUE(w.rig.master.status(1).missing);
  EXPECT_FALSE(w.rig.master.status(1).feedback_fresh);
  // The others are still cycled: SYNC and their RPDOs go on, none for the missing one.
  EXPECT_TRUE(w.rig.master.cycle_running());
  const std::size_t from = w.rig.sent.size();
  w.rig.cycles(5);
  int rpdo_1 = 0, rpdo_2 = 0;
  for (std::size_t i = from; i < w.rig.sent.size(); ++i) {
    rpdo_1 += w.rig.sent[i].id == 0x201;
    rpdo_2 += w.rig.sent[i].id == 0x202;
  }
  EXPECT_EQ(rpdo_1, 5);
  EXPECT_EQ(rpdo_2, 0);

  const std::int64_t on = w.rig.now + 3 * kS;
  w.run_until(on);
  w.power_on(1);
  w.run_until(on + 1 * kS);
  EXPECT_TRUE(w.rig.master.booted());
  EXPECT_TRUE(w.rig.master.configured(1));
  EXPECT_FALSE(w.rig.master.status(1).missing);
  EXPECT_EQ(w.count(EventKind::kBootDone), 2u);
  EXPECT_EQ(w.count(EventKind::kNodeMissing), 1u);
}

TEST(LateDrives, ARebootedDriveIsBootedAgainWithoutARequest) {
  Watch w(with_retries(), 3);
  w.run_until(1 * kS);
  ASSERT_TRUE(w.rig.master.booted());
  w.power_on(2);  // a power glitch: boot-up, defaults again
  EXPECT_FALSE(w.rig.master.configured(2)) << "its configuration is gone";
  w.run_until(2 * kS);
  EXPECT_TRUE(w.rig.master.configured(2));
  EXPECT_EQ(w.count(EventKind::kNodeRebooted), 1u);
  EXPECT_EQ(w.count(EventKind::kBootDone), 2u);
  EXPECT_EQ(w.count(EventKind::kNodeMissing), 0u);
}

TEST(LateDrives, AReturningDriveThatRefusesItsBootIsRetriedOnTheBackOffOnly) {
  Watch w(with_retries(), 3, 2);
  w.run_until(1 * kS);
  w.rig.drive(2).refuse_mode = true;  // answers, but never shows CSP in 0x6061
  w.power_on(2);
  const std::size_t before = w.boot_starts.size();
  w.run_until(11 * kS);
  EXPECT_FALSE(w.rig.master.configured(2));
  EXPECT_GE(w.count(EventKind::kBootFailed), 1u) << "the refusal is reported";
  // Not back to back: about every 4 s once the wait has doubled up (0.5 + 1 + 2 + 4 + 4).
  const std::size_t boots = w.boot_starts.size() - before;
  EXPECT_GE(boots, 2u);
  EXPECT_LE(boots, 8u);
}

}  // namespace
}  // namespace gantry::canopen
