// The RT loop body against three simulated drives on the in-process bus, with an injected clock:
// boot, enable, stream a planned job; every setpoint reaches the drives in order with no SYNC
// gap and within one count of the plan; the loop body allocates nothing; an empty ring during a
// move holds the last target and is counted.

#include "runtime/cycle_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>

#include "alloc_counter.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/sampling.hpp"
#include "runtime/embedded_sim.hpp"
#include "runtime/rt_thread.hpp"

namespace gantry::runtime {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;  // 1 ms
constexpr double kCountsPerMm = 1000.0;

struct Rig {
  can::InProcessNetwork net;
  std::unique_ptr<can::InProcessBus> bus;
  std::unique_ptr<EmbeddedSim> sim;
  std::unique_ptr<canopen::Master> master;
  SetpointRing ring{8192};
  RtEventQueue events{4096};
  RtShared shared;
  std::unique_ptr<CycleLoop> loop;
  std::int64_t now = 1'000'000'000;

  explicit Rig(int max_missed_tpdo = 3) {
    can::InProcessBusOptions opt;
    opt.name = "master";
    opt.rx_capacity = 4096;
    opt.tx_queue_capacity = 1024;
    bus = net.attach(opt);
    std::vector<sim::DriveConfig> drives(3);
    canopen::MasterConfig mc;
    mc.cycle_period_us = 1000;
    mc.max_missed_tpdo = max_missed_tpdo;
    for (int i = 0; i < 3; ++i) {
      drives[i].node_id = static_cast<std::uint8_t>(i + 1);
      drives[i].axis.counts_per_mm = kCountsPerMm;
      canopen::DriveSetup d;
      d.node_id = static_cast<std::uint8_t>(i + 1);
      d.following_error_window = 1'000'000;
      mc.drives.push_back(d);
    }
    sim = std::make_unique<EmbeddedSim>(net, drives);
    master = std::make_unique<canopen::Master>(mc);
    CycleConfig cc;
    for (auto& s : cc.scales) s.counts_per_mm = kCountsPerMm;
    loop = std::make_unique<CycleLoop>(cc, *bus, *master, ring, events, shared);
    net.set_time(now);
    sim->start(now);
    loop->start(now);
  }

  void step() {
    now += kPeriod;
    net.set_time(now);
    loop->run_once(now);
    sim->pump(now + kPeriod / 2);
  }

  bool run_until(const std::function<bool()>& done, int max_cycles) {
    for (int i = 0; i < max_cycles; ++i) {
      if (done()) return true;
      step();
    }
    return done();
  }
};

Trajectory planned_job() {
  InterpolationInput in;
  in.method = Method::k5455;
  in.via_points.resize(5, 3);
  in.via_points << 0, 0, 0, 10, 5, 8, 40, 30, 12, 70, 35, 4, 80, 40, 0;
  in.durations = {0.15, 0.2, 0.2, 0.15};
  auto r = interpolate(in);
  EXPECT_TRUE(r);
  return r.value();
}

std::vector<Setpoint> setpoints(const Trajectory& traj, std::uint32_t job) {
  std::vector<Setpoint> out;
  const std::size_t n = sample_count(traj.duration(), 0.001);
  for (std::size_t i = 0; i < n; ++i) {
    Setpoint s;
    s.job_id = job;
    s.index = static_cast<std::uint32_t>(i);
    s.count = static_cast<std::uint32_t>(n);
    s.t = sample_time(i, traj.duration(), 0.001);
    for (int a = 0; a < 3; ++a) {
      const AxisState st = traj.state(a, s.t);
      s.position[a] = st.p;
      s.velocity[a] = st.v;
      s.acceleration[a] = st.a;
    }
    if (i == 0) s.flags |= kFirstOfJob;
    if (i + 1 == n) s.flags |= kLastOfJob;
    out.push_back(s);
  }
  return out;
}

TEST(CycleLoop, BootsEnablesAndStreamsEverySetpointInOrder) {
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000)) << "boot";
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000)) << "enable";
  for (int i = 0; i < 20; ++i) rig.step();

  const auto sps = setpoints(planned_job(), 7);
  std::vector<std::size_t> start_index(3);
  {
    std::lock_guard lock(rig.sim->mutex());
    for (int d = 0; d < 3; ++d)
      start_index[d] = rig.sim->network().drives()[d]->record().samples().size();
  }
  for (const auto& s : sps) ASSERT_TRUE(rig.ring.push(s));

  long loop_allocations = 0;
  for (std::size_t i = 0; i < sps.size() + 10; ++i) {
    rig.now += kPeriod;
    rig.net.set_time(rig.now);
    gantry::test::start_counting_allocations();
    rig.loop->run_once(rig.now);
    loop_allocations += gantry::test::stop_counting_allocations();
    rig.sim->pump(rig.now + kPeriod / 2);
  }
  EXPECT_EQ(loop_allocations, 0) << "the RT loop body allocated";
  EXPECT_EQ(rig.shared.finished_job.load(), 7u);
  EXPECT_EQ(rig.shared.underruns.load(), 0u);
  EXPECT_FALSE(rig.shared.fault.load());

  std::lock_guard lock(rig.sim->mutex());
  for (int d = 0; d < 3; ++d) {
    const auto& rec = rig.sim->network().drives()[d]->record().samples();
    // The first job setpoint takes effect at the first SYNC after it was pushed.
    ASSERT_GE(rec.size(), start_index[d] + sps.size());
    std::size_t first = start_index[d];
    for (std::size_t i = 0; i < sps.size(); ++i) {
      const auto& r = rec[first + i];
      const double expected = std::round(sps[i].position[d] * kCountsPerMm);
      ASSERT_NEAR(r.target, expected, 1.0) << "drive " << d << " setpoint " << i;
      ASSERT_TRUE(r.followed);
      if (i > 0) {
        ASSERT_EQ(r.sync_count, rec[first + i - 1].sync_count + 1) << "SYNC gap at " << i;
      }
    }
  }
}

TEST(CycleLoop, EmptyRingDuringAMoveHoldsAndCounts) {
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  auto sps = setpoints(planned_job(), 9);
  // Only the first 100 setpoints arrive: the planner "stalls" mid-move.
  for (std::size_t i = 0; i < 100; ++i) ASSERT_TRUE(rig.ring.push(sps[i]));
  for (int i = 0; i < 150; ++i) rig.step();
  EXPECT_EQ(rig.shared.underruns.load(), 50u);
  EXPECT_TRUE(rig.shared.moving.load());
  const auto held = rig.shared.commanded.read();
  EXPECT_EQ(held.index, 99u);
  std::lock_guard lock(rig.sim->mutex());
  const auto& rec = rig.sim->network().drives()[0]->record().samples();
  // The last 50 targets all equal setpoint 99: held, not extrapolated, no jump.
  const double hold = std::round(sps[99].position[0] * kCountsPerMm);
  for (std::size_t i = rec.size() - 45; i < rec.size(); ++i) EXPECT_NEAR(rec[i].target, hold, 1.0);
}

TEST(CycleLoop, AnEnableThatFailsIsAFault) {
  // Drive 2 keeps its last statusword (switch on disabled) but sends no new one, so the enable
  // sequence cannot go on; TPDO silence is set far off so that it is not what stops the loop.
  Rig rig(1'000'000);
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.sim->with_drives([](sim::Network& n, sim::FrameSink&) { n.find(2)->set_tpdo_dropped(true); });
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.fault.load(); }, 2000))
      << "the failed enable was not reported as a fault";
  EXPECT_EQ(static_cast<canopen::EventKind>(rig.shared.fault_kind.load()),
            canopen::EventKind::kStateMachineFailed);
  EXPECT_EQ(rig.shared.fault_node.load(), 2u);
  EXPECT_FALSE(rig.shared.enabled.load());
}

TEST(RtThreadDeadline, ALateWakeUpRunsWithTheLastGridPointThatHasPassed) {
  std::int64_t missed = -1;
  EXPECT_EQ(cycle_deadline(1000, 1003, 10, &missed), 1000);  // late, within the period
  EXPECT_EQ(missed, 0);
  EXPECT_EQ(cycle_deadline(1000, 1010, 10, &missed), 1010);  // exactly one period late
  EXPECT_EQ(missed, 1);
  // Stopped for 4.5 s at a 10 ms period: the cycle runs on the grid point just gone, not with a
  // time 4.5 s old.
  EXPECT_EQ(cycle_deadline(0, 4'500'000'007, 10'000'000, &missed), 4'500'000'000);
  EXPECT_EQ(missed, 450);
}

TEST(CycleLoop, PublishesTheBusCountersAndCountsEachLostFrameOnce) {
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  EXPECT_EQ(rig.shared.tx_enobufs.load(), 0u);
  // A medium that takes no frames (a full interface queue): 1500 cycles of SYNC, RPDOs and
  // heartbeats fill the 1024-frame user-space queue, and the rest is dropped.
  rig.net.hold(true);
  for (int i = 0; i < 1500; ++i) rig.step();
  const can::BusCounters c = rig.bus->counters();
  EXPECT_GT(c.dropped, 0u);
  EXPECT_EQ(rig.shared.tx_dropped.load(), c.dropped) << "a lost frame was counted twice";
  EXPECT_EQ(rig.shared.tx_queued.load(), c.queued);
  EXPECT_GE(rig.shared.tx_queued.load(), 1024u);
  EXPECT_GT(rig.shared.tx_enobufs.load(), 0u);
  EXPECT_EQ(rig.shared.tx_enobufs.load(), c.enobufs);
  rig.net.hold(false);
  rig.step();
  EXPECT_EQ(rig.bus->tx_queue_size(), 0u);
  EXPECT_EQ(rig.shared.tx_dropped.load(), c.dropped) << "nothing more was lost once released";
}

}  // namespace
}  // namespace gantry::runtime
