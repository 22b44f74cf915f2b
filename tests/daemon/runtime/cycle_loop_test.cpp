// The RT loop body against three simulated drives on the in-process bus, with an injected clock:
// boot, enable, stream a planned job; every setpoint reaches the drives in order with no SYNC
// gap and within one count of the plan; the loop body allocates nothing; an empty ring during a
// move ends the job on the loop's own jerk-limited ramp (every setpoint's p, v, a, j checked) and
// is a fault, and what comes for the job afterwards is dropped.

#include "gantry/runtime/cycle_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <optional>

#include "../../support/setpoint_checks.hpp"
#include "alloc_counter.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/protocol/reply.hpp"
#include "gantry/runtime/embedded_sim.hpp"
#include "gantry/runtime/rt_thread.hpp"
#include "gantry/sampling.hpp"

namespace gantry::runtime {
namespace {

constexpr std::int64_t kPeriod = 1'000'000;  // 1 ms
constexpr double kCountsPerMm = 1000.0;

// The machine limits of the rig: the job below stays inside them.
Limits rig_limits() { return Limits::symmetric(3, 1000.0, 20000.0, 400000.0); }

struct Rig {
  can::InProcessNetwork net;
  std::unique_ptr<can::InProcessBus> bus;
  std::unique_ptr<EmbeddedSim> sim;
  std::unique_ptr<canopen::Master> master;
  SetpointRing ring{8192};
  RtEventQueue events{4096};
  RtShared shared;
  SetpointTrace trace{1 << 15};
  SetpointTrace job_trace{
      1 << 15};  // the daemon's job trace (nobody drains it: it fills and drops)
  std::unique_ptr<CycleLoop> loop;
  std::int64_t now = 1'000'000'000;

  // dual_x: x is a dual-drive axis, its second drive node 4 (drive 3: sign -1, 5000 counts of
  // offset, a 0.5 mm skew window).
  explicit Rig(int max_missed_tpdo = 3, std::uint32_t underrun_fault_cycles = 1,
               const std::function<void(CycleConfig&)>& tweak = {}, bool dual_x = false) {
    can::InProcessBusOptions opt;
    opt.name = "master";
    opt.rx_capacity = 4096;
    opt.tx_queue_capacity = 1024;
    bus = net.attach(opt);
    const int n = dual_x ? 4 : 3;
    std::vector<sim::DriveConfig> drives(n);
    canopen::MasterConfig mc;
    mc.cycle_period_us = 1000;
    mc.max_missed_tpdo = max_missed_tpdo;
    for (int i = 0; i < n; ++i) {
      drives[i].node_id = static_cast<std::uint8_t>(i + 1);
      drives[i].axis.counts_per_mm = kCountsPerMm;
      canopen::DriveSetup d;
      d.node_id = static_cast<std::uint8_t>(i + 1);
      d.following_error_window = 1'000'000;
      mc.drives.push_back(d);
    }
    if (dual_x) drives[3].axis.initial_position_mm = 5.0;  // 5000 counts: square with node 1
    sim = std::make_unique<EmbeddedSim>(net, drives);
    master = std::make_unique<canopen::Master>(mc);
    CycleConfig cc;
    for (auto& s : cc.scales) s.counts_per_mm = kCountsPerMm;
    if (dual_x) {
      cc.scales[3] = {kCountsPerMm, -1, 5000};
      cc.drive_axis[3] = 0;
      cc.second_drive[0] = 3;
      cc.skew_window_mm[0] = 0.5;
    }
    cc.limits = rig_limits();
    cc.underrun_fault_cycles = underrun_fault_cycles;
    if (tweak) tweak(cc);
    loop = std::make_unique<CycleLoop>(cc, *bus, *master, ring, events, shared);
    loop->set_trace(&trace);
    loop->set_job_trace(&job_trace);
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

  std::vector<SentSetpoint> drain_trace() {
    std::vector<SentSetpoint> out;
    SentSetpoint e;
    while (trace.pop(e)) out.push_back(e);
    return out;
  }
  bool underrun_fault() const {
    return shared.fault.load() &&
           shared.fault_source.load() == static_cast<std::uint32_t>(FaultSource::kLoop) &&
           shared.fault_kind.load() == static_cast<std::uint32_t>(LoopFault::kSetpointUnderrun);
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
      s.jerk[a] = st.j;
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
  EXPECT_EQ(gantry::test::check_setpoints(rig.drain_trace(), 1e-3, rig_limits()), "");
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

// A dual-drive x (nodes 1 and 4): both drives are sent x's setpoint, each in its own counts,
// with no allocation in the loop body; node 4 slipping is FAULT skew naming both nodes, still
// without allocating.
TEST(CycleLoop, DualDriveAxisSendsBothDrivesTheSetpointAndFaultsOnSkewWithoutAllocating) {
  Rig rig(3, 1, {}, true);
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000)) << "boot";
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000)) << "enable";
  for (int i = 0; i < 20; ++i) rig.step();
  const auto sps = setpoints(planned_job(), 7);
  for (const auto& s : sps) ASSERT_TRUE(rig.ring.push(s));
  long allocations = 0;
  auto counted_step = [&] {
    rig.now += kPeriod;
    rig.net.set_time(rig.now);
    gantry::test::start_counting_allocations();
    rig.loop->run_once(rig.now);
    allocations += gantry::test::stop_counting_allocations();
    rig.sim->pump(rig.now + kPeriod / 2);
  };
  for (std::size_t i = 0; i < sps.size() + 10; ++i) counted_step();
  EXPECT_EQ(allocations, 0) << "the RT loop body allocated";
  EXPECT_FALSE(rig.shared.fault.load()) << "two square drives on one setpoint";
  const auto trace = rig.drain_trace();
  EXPECT_EQ(gantry::test::check_setpoints(trace, 1e-3, rig_limits()), "");
  for (const auto& d : {gantry::test::TracedDrive{0, 0, {kCountsPerMm, 1, 0}},
                        gantry::test::TracedDrive{3, 0, {kCountsPerMm, -1, 5000}}}) {
    EXPECT_EQ(gantry::test::check_drive_targets(trace, 1e-3, rig_limits(), d), "");
  }
  std::size_t both = 0;
  for (const auto& e : trace) {
    if (!(e.followed[0] && e.followed[3])) continue;
    ++both;
    ASSERT_EQ(e.targets[3], 5000 - e.targets[0]);
  }
  EXPECT_GE(both, sps.size());
  {
    std::lock_guard lock(rig.sim->mutex());
    rig.sim->network().find(4)->set_slip(10.0);  // 0.5 mm in about 50 ms
  }
  for (int i = 0; i < 200 && !rig.shared.fault.load(); ++i) counted_step();
  EXPECT_EQ(allocations, 0) << "the skew check allocated";
  ASSERT_TRUE(rig.shared.fault.load());
  EXPECT_EQ(rig.shared.fault_source.load(), static_cast<std::uint32_t>(FaultSource::kLoop));
  EXPECT_EQ(rig.shared.fault_kind.load(), static_cast<std::uint32_t>(LoopFault::kSkew));
  EXPECT_EQ(rig.shared.fault_node.load(), 1u);
  const std::uint32_t detail = rig.shared.fault_detail.load();
  EXPECT_EQ(detail >> 24, 1u);
  EXPECT_EQ((detail >> 16) & 0xFF, 4u);
  EXPECT_GE(detail & 0xFFFF, 500u);  // beyond 0.5 mm, in whole um rounded down
  EXPECT_LT(detail & 0xFFFF, 600u);
  EXPECT_EQ(rig.shared.fault_code.load(), detail & 0xFFFF);
  // A skew that outlasts the fault's clear (RESET) is the fault again at once.
  rig.shared.clear_fault.post();
  for (int i = 0; i < 3; ++i) counted_step();
  EXPECT_TRUE(rig.shared.fault.load()) << "the beam is still skewed";
  EXPECT_EQ(rig.shared.fault_kind.load(), static_cast<std::uint32_t>(LoopFault::kSkew));
  EXPECT_EQ(rig.shared.faults_cleared.load(), 1u);
}

// A beam racked within the window (node 4's encoder reads 0.2 mm off, seen at its next enable)
// keeps its skew: no step at the enable or the first setpoint, node 4 follows x at that offset.
TEST(CycleLoop, DualDriveAxisKeepsASkewWithinTheWindowInsteadOfClosingItByAStep) {
  Rig rig(3, 1, {}, true);
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000)) << "boot";
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000)) << "enable";
  for (int i = 0; i < 20; ++i) rig.step();
  rig.shared.disable.post();
  ASSERT_TRUE(rig.run_until([&] { return !rig.shared.enabled.load(); }, 2000)) << "disable";
  {
    // Its frame moves with its reading (the drive controls on what it reports), as a racked
    // beam's end does.
    std::lock_guard lock(rig.sim->mutex());
    rig.sim->network().find(4)->set_position_offset(static_cast<std::int32_t>(0.2 * kCountsPerMm));
  }
  for (int i = 0; i < 5; ++i) rig.step();
  ASSERT_TRUE(rig.run_until([&] { return !rig.shared.enabled.load(); }, 2000)) << "disable";
  rig.drain_trace();  // from here: the enable, the cycles held after it, the job
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000)) << "enable again";
  for (int i = 0; i < 20; ++i) rig.step();
  ASSERT_FALSE(rig.shared.fault.load()) << "0.2 mm is within the 0.5 mm window";
  const auto sps = setpoints(planned_job(), 7);
  for (const auto& s : sps) ASSERT_TRUE(rig.ring.push(s));
  for (std::size_t i = 0; i < sps.size() + 10; ++i) rig.step();
  EXPECT_FALSE(rig.shared.fault.load())
      << "fault source " << rig.shared.fault_source.load() << " kind "
      << rig.shared.fault_kind.load() << " node " << rig.shared.fault_node.load() << " detail "
      << rig.shared.fault_detail.load();
  const auto trace = rig.drain_trace();
  EXPECT_EQ(gantry::test::check_setpoints(trace, 1e-3, rig_limits()), "");
  std::optional<std::int32_t> skew;  // node 4's counts off 5000 - node 1's
  std::vector<std::int32_t> node4;
  std::size_t both = 0;
  for (const auto& e : trace) {
    if (!(e.followed[0] && e.followed[3])) continue;
    ++both;
    const std::int32_t off = e.targets[3] - (5000 - e.targets[0]);
    if (!skew) skew = off;
    ASSERT_EQ(off, *skew) << "node 4 keeps its offset, from the enable on";
    node4.push_back(e.targets[3]);
  }
  // What node 4 was sent changes its speed by no more than x's acceleration limit allows in one
  // cycle (the rig's 20000 mm/s^2), + rounding: no step at the enable or at the first setpoint.
  for (std::size_t i = 2; i < node4.size(); ++i) {
    const double dv = (node4[i] - node4[i - 1]) - (node4[i - 1] - node4[i - 2]);
    ASSERT_LE(std::abs(dv), 20000.0 * 1e-6 * kCountsPerMm + 2) << "node 4 at " << i;
  }
  EXPECT_GE(both, sps.size());
  ASSERT_TRUE(skew.has_value());
  // The slip moved node 4's reading, the hold offset is in its own counts (sign -1).
  EXPECT_GT(std::abs(*skew), 0.1 * kCountsPerMm);
  EXPECT_LT(std::abs(*skew), 0.5 * kCountsPerMm);
}

TEST(CycleLoop, EmptyRingDuringAMoveStopsOnAJerkLimitedRampAndIsAFault) {
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  auto sps = setpoints(planned_job(), 9);
  ASSERT_GT(std::abs(sps[99].velocity[0]), 50.0) << "the job should be at speed at setpoint 99";
  rig.drain_trace();
  // Only the first 100 setpoints arrive: the planner "stalls" mid-move.
  for (std::size_t i = 0; i < 100; ++i) ASSERT_TRUE(rig.ring.push(sps[i]));
  long allocations = 0;
  for (int i = 0; i < 700; ++i) {
    rig.now += kPeriod;
    rig.net.set_time(rig.now);
    gantry::test::start_counting_allocations();
    rig.loop->run_once(rig.now);
    allocations += gantry::test::stop_counting_allocations();
    rig.sim->pump(rig.now + kPeriod / 2);
  }
  EXPECT_EQ(allocations, 0) << "the underrun ramp allocated";
  EXPECT_TRUE(rig.underrun_fault()) << "an underrun during a move must be FAULT 6";
  EXPECT_EQ(rig.shared.fault_detail.load(), 0u) << "0: the loop's own ramp";
  EXPECT_FALSE(rig.shared.moving.load()) << "the ramp should have ended at rest";
  EXPECT_GT(rig.shared.underruns.load(), 10u);
  const auto trace = rig.drain_trace();
  ASSERT_GT(trace.size(), 600u);
  EXPECT_EQ(gantry::test::check_setpoints(trace, 1e-3, rig_limits()), "");
  const auto& last = trace.back().setpoint;
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(last.velocity[a], 0.0);
    EXPECT_EQ(last.acceleration[a], 0.0);
  }
  {
    // What the drives received: no step beyond v dt, no speed change beyond a dt^2 (+ rounding).
    std::lock_guard lock(rig.sim->mutex());
    for (int d = 0; d < 3; ++d) {
      const auto& rec = rig.sim->network().drives()[d]->record().samples();
      for (std::size_t i = rec.size() - 650; i < rec.size(); ++i) {
        const double v = rec[i].target - rec[i - 1].target;
        const double dv = v - (rec[i - 1].target - rec[i - 2].target);
        ASSERT_LE(std::abs(v), 1000.0 * 1e-3 * kCountsPerMm + 1) << "drive " << d << " at " << i;
        ASSERT_LE(std::abs(dv), 20000.0 * 1e-6 * kCountsPerMm + 2) << "drive " << d << " at " << i;
      }
      EXPECT_EQ(rec.back().target, rec[rec.size() - 50].target) << "drive " << d << " not at rest";
    }
  }
  // The planner catches up late: the rest of the job is dropped, never sent (no jump back onto
  // the plan), and its end still counts as the end of the stream.
  const auto finished = rig.shared.finished_count.load();
  for (std::size_t i = 100; i < sps.size(); ++i) ASSERT_TRUE(rig.ring.push(sps[i]));
  for (int i = 0; i < 20; ++i) rig.step();
  EXPECT_EQ(rig.shared.discarded.load(), sps.size() - 100);
  EXPECT_EQ(rig.shared.finished_count.load(), finished + 1);
  auto after = rig.drain_trace();
  for (const auto& e : after) EXPECT_EQ(e.targets, trace.back().targets) << "moved after the stop";
  // A new job from where the axes stand is taken again.
  Setpoint next = trace.back().setpoint;
  next.job_id = 10;
  next.index = 0;
  next.count = 1;
  next.flags = kFirstOfJob | kLastOfJob;
  ASSERT_TRUE(rig.ring.push(next));
  rig.step();
  after = rig.drain_trace();
  ASSERT_FALSE(after.empty());
  EXPECT_TRUE(after.back().from_ring) << "the next job's setpoint was dropped";
  EXPECT_EQ(rig.shared.finished_job.load(), 10u);
}

// The loop runs a jog itself: started, refreshed, given a new velocity, stopped by its dead-man,
// with no allocation in any cycle; every setpoint within the limits, the other axes held, the
// end published with why after the commanded state it ended at.
TEST(CycleLoop, RunsAJogWithoutAllocatingAndStopsItOnTheDeadman) {
  Rig rig(3, 1, [](CycleConfig& cc) {
    for (auto& l : cc.jog_limits) l = {-500.0, 500.0, 200.0, 2000.0, 40000.0};
    cc.jog_deadman_ns = 50'000'000;
  });
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  rig.drain_trace();
  auto post_jog = [&](std::uint32_t session, double v) {
    rig.shared.jog_axis.store(1);
    rig.shared.jog_session.store(session);
    rig.shared.jog_velocity.store(v);
    rig.shared.jog.post();
  };
  long allocations = 0;
  auto cycles = [&](int n) {
    for (int i = 0; i < n; ++i) {
      rig.now += kPeriod;
      rig.net.set_time(rig.now);
      gantry::test::start_counting_allocations();
      rig.loop->run_once(rig.now);
      allocations += gantry::test::stop_counting_allocations();
      rig.sim->pump(rig.now + kPeriod / 2);
    }
  };
  post_jog(1, 100.0);
  for (int k = 0; k < 10; ++k) {  // refreshed every 30 ms: the dead-man (50 ms) holds
    cycles(30);
    post_jog(1, k < 5 ? 100.0 : -50.0);
  }
  EXPECT_TRUE(rig.shared.moving.load());
  EXPECT_EQ(rig.shared.jog_ended_session.load(), 0u);
  cycles(400);  // no refresh: the dead-man's stop, then at rest
  EXPECT_EQ(allocations, 0) << "the RT loop body allocated during a jog";
  EXPECT_EQ(rig.shared.jog_ended_session.load(), 1u);
  EXPECT_EQ(rig.shared.jog_end.load(),
            static_cast<std::uint32_t>(daemon::protocol::JogEnd::kDeadman));
  EXPECT_FALSE(rig.shared.moving.load());
  const auto trace = rig.drain_trace();
  EXPECT_EQ(gantry::test::check_setpoints(trace, 1e-3, rig_limits()), "");
  const auto end = rig.shared.commanded.read();
  EXPECT_EQ(end.position[1], trace.back().setpoint.position[1]);
  EXPECT_EQ(end.velocity[1], 0.0);
  for (const auto& e : trace) {
    EXPECT_EQ(e.setpoint.position[0], trace.front().setpoint.position[0]);
    EXPECT_EQ(e.setpoint.position[2], trace.front().setpoint.position[2]);
  }
  // A refresh of the session that ended does not start it again; a new session does.
  post_jog(1, 100.0);
  cycles(5);
  EXPECT_FALSE(rig.shared.moving.load());
  post_jog(2, 100.0);
  cycles(5);
  EXPECT_TRUE(rig.shared.moving.load());
  rig.shared.jog_stop.post();
  cycles(300);
  EXPECT_EQ(rig.shared.jog_ended_session.load(), 2u);
  EXPECT_EQ(rig.shared.jog_end.load(), static_cast<std::uint32_t>(daemon::protocol::JogEnd::kStop));
  EXPECT_EQ(allocations, 0);
}

// A jog by distance in the loop: the move (planned in the loop when it starts: core's S-curve,
// in closed form) and every cycle of it allocate nothing; it ends exactly at the target, why 6.
TEST(CycleLoop, RunsAJogByDistanceWithoutAllocating) {
  Rig rig(3, 1, [](CycleConfig& cc) {
    for (auto& l : cc.jog_limits) l = {-500.0, 500.0, 200.0, 2000.0, 40000.0, 0.005};
    cc.jog_deadman_ns = 50'000'000;
  });
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  rig.drain_trace();
  const double z0 = rig.shared.commanded.read().position[2];
  auto post_jog = [&] {
    rig.shared.jog_axis.store(2);
    rig.shared.jog_session.store(1);
    rig.shared.jog_velocity.store(-150.0);
    rig.shared.jog_distance.store(-42.125);
    rig.shared.jog.post();
  };
  long allocations = 0;
  int cycles_run = 0;
  post_jog();
  while (rig.shared.jog_ended_session.load() == 0 && cycles_run < 5000) {
    rig.now += kPeriod;
    rig.net.set_time(rig.now);
    gantry::test::start_counting_allocations();
    rig.loop->run_once(rig.now);
    allocations += gantry::test::stop_counting_allocations();
    rig.sim->pump(rig.now + kPeriod / 2);
    if (++cycles_run % 30 == 0) post_jog();  // the dead-man's refresh
  }
  EXPECT_EQ(allocations, 0) << "the RT loop body allocated during a jog by distance";
  ASSERT_EQ(rig.shared.jog_ended_session.load(), 1u);
  EXPECT_EQ(rig.shared.jog_end.load(),
            static_cast<std::uint32_t>(daemon::protocol::JogEnd::kDistanceReached));
  const auto trace = rig.drain_trace();
  EXPECT_EQ(gantry::test::check_setpoints(trace, 1e-3, rig_limits()), "");
  EXPECT_EQ(rig.shared.commanded.read().position[2], z0 - 42.125);
  EXPECT_EQ(trace.back().setpoint.position[2], z0 - 42.125);
}

TEST(CycleLoop, RingRefilledDuringTheUnderrunRampIsTheFaultAtOnce) {
  // FAULT 6 only after 1000 empty cycles, but the ring refills 5 cycles into the ramp: the axes
  // have left the plan, so the job cannot resume; the fault comes at once and the ramp goes on.
  Rig rig(3, 1000);
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  auto sps = setpoints(planned_job(), 9);
  rig.drain_trace();
  for (std::size_t i = 0; i < 100; ++i) ASSERT_TRUE(rig.ring.push(sps[i]));
  for (int i = 0; i < 105; ++i) rig.step();
  EXPECT_FALSE(rig.shared.fault.load()) << "fault before the bound";
  EXPECT_TRUE(rig.shared.moving.load());
  for (std::size_t i = 100; i < sps.size(); ++i) ASSERT_TRUE(rig.ring.push(sps[i]));
  rig.step();
  EXPECT_TRUE(rig.underrun_fault()) << "the refill did not end the job";
  ASSERT_TRUE(rig.run_until([&] { return !rig.shared.moving.load(); }, 2000));
  EXPECT_EQ(gantry::test::check_setpoints(rig.drain_trace(), 1e-3, rig_limits()), "");
}

TEST(CycleLoop, UnderrunWithNoRampWithinTheLimitsQuickStopsTheDrives) {
  // A last setpoint faster than the machine limits (no plan gives one; the guard still holds):
  // no ramp stays within them, so the drives are told to quick-stop.
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.enabled.load(); }, 2000));
  Setpoint s = rig.drain_trace().back().setpoint;
  s.job_id = 3;
  s.count = 1000;
  s.flags = kFirstOfJob;
  s.velocity[0] = 5000.0;  // above the rig's 1000 mm/s
  ASSERT_TRUE(rig.ring.push(s));
  rig.step();
  rig.step();
  EXPECT_TRUE(rig.underrun_fault());
  EXPECT_EQ(rig.shared.fault_detail.load(), 1u) << "1: the drives' quick stop";
  EXPECT_FALSE(rig.shared.moving.load());
  ASSERT_TRUE(rig.run_until([&] { return !rig.shared.enabled.load(); }, 200))
      << "the drives did not leave operation enabled";
  EXPECT_EQ(rig.master->status(0).request, canopen::Cia402Request::kQuickStop);
}

TEST(CycleLoop, AnEnableThatFailsIsAFault) {
  // Drive 2 keeps its last statusword (switch on disabled) but sends no new one, so the enable
  // sequence cannot go on; TPDO silence is set far off so that it is not what stops the loop.
  Rig rig(1'000'000);
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.sim->with_drives([](sim::Network& n, can::FrameSink&) { n.find(2)->set_tpdo_dropped(true); });
  rig.shared.enable.post();
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.fault.load(); }, 2000))
      << "the failed enable was not reported as a fault";
  EXPECT_EQ(static_cast<canopen::EventKind>(rig.shared.fault_kind.load()),
            canopen::EventKind::kStateMachineFailed);
  EXPECT_EQ(rig.shared.fault_node.load(), 2u);
  EXPECT_FALSE(rig.shared.enabled.load());
}

TEST(CycleLoop, LateCyclesInARowAndALateWakeUpAreFaults) {
  Rig rig(3, 1, [](CycleConfig& c) {
    c.overrun_fault_cycles = 3;
    c.max_late_ns = 5'000'000;
  });
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  auto cycle = [&](std::int64_t late_ns, std::uint64_t missed) {
    rig.now += kPeriod;
    rig.net.set_time(rig.now);
    rig.loop->run_once(rig.now, {late_ns, missed});
    rig.sim->pump(rig.now + kPeriod / 2);
  };
  auto overrun = [&] {
    return rig.shared.fault.load() &&
           rig.shared.fault_kind.load() == static_cast<std::uint32_t>(LoopFault::kCycleOverrun);
  };
  // Two late cycles, one on time, two late: no run of three.
  cycle(1'200'000, 1);
  cycle(1'100'000, 1);
  cycle(100'000, 0);
  cycle(1'300'000, 1);
  cycle(1'300'000, 1);
  EXPECT_FALSE(rig.shared.fault.load());
  cycle(2'500'000, 2);  // the third in a row
  EXPECT_TRUE(overrun());
  EXPECT_EQ(rig.shared.fault_code.load(), 3u);
  EXPECT_EQ(rig.shared.fault_detail.load(), 0u);

  Rig late(3, 1, [](CycleConfig& c) { c.max_late_ns = 5'000'000; });
  ASSERT_TRUE(late.run_until([&] { return late.shared.booted.load(); }, 5000));
  late.now += 6 * kPeriod;
  late.loop->run_once(late.now, {6'000'000, 6});  // one wake-up 6 ms late
  EXPECT_TRUE(late.shared.fault.load());
  EXPECT_EQ(late.shared.fault_kind.load(), static_cast<std::uint32_t>(LoopFault::kCycleOverrun));
  EXPECT_EQ(late.shared.fault_code.load(), 6000u);
  EXPECT_EQ(late.shared.fault_detail.load(), 1u);
}

// The trace's time stamp (docs/trace.md, t_woke): the RT thread's wake-up when it measured one,
// the cycle's own time when a test injects it.
TEST(CycleLoop, EachRecordCarriesTheWakeUpOfItsCycle) {
  Rig rig;
  ASSERT_TRUE(rig.run_until([&] { return rig.shared.booted.load(); }, 5000));
  rig.step();
  rig.drain_trace();
  rig.now += kPeriod;
  rig.net.set_time(rig.now);
  rig.loop->run_once(rig.now, {340'000, 0, rig.now + 340'000});
  rig.sim->pump(rig.now + kPeriod / 2);
  rig.step();
  const auto records = rig.drain_trace();
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].woke_ns, rig.now - kPeriod + 340'000);
  EXPECT_EQ(records[1].woke_ns, rig.now);
  EXPECT_EQ(records[1].sync, records[0].sync + 1);
}

TEST(RtThreadTiming, ABodyThatRunsPastTheNextDeadlineIsReportedToTheNextCycle) {
  RtThread rt;
  RtThreadOptions o;
  o.period_ns = 2'000'000;
  o.priority = 0;
  std::vector<CycleTiming> seen;
  seen.reserve(100);
  std::atomic<int> n{0};
  rt.start(o, [&](std::int64_t) {
    if (n.load() < 100) seen.push_back(rt.timing());
    if (n.fetch_add(1) == 5) std::this_thread::sleep_for(std::chrono::milliseconds(11));
  });
  while (n.load() < 20) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  rt.stop();
  ASSERT_GE(seen.size(), 7u);
  EXPECT_GE(seen[6].missed, 4u) << "the body of cycle 5 ran 11 ms of a 2 ms period";
  // The wake-up the thread measured: after the cycle's deadline, and later than the last one's.
  for (std::size_t k = 1; k < seen.size(); ++k) {
    EXPECT_GT(seen[k].woke_ns, seen[k - 1].woke_ns) << "cycle " << k;
  }
  EXPECT_GE(seen[6].woke_ns - seen[5].woke_ns, 11'000'000);
  EXPECT_GE(rt.overruns(), 4u);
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

// What gantryd's require_realtime refuses on: a CPU that no process has is a system refusal with
// errno's text, and nothing asked for is nothing refused.
TEST(RtThreadProbe, ARefusedCpuIsASystemErrorThatNamesTheCpu) {
  RtThreadOptions o;
  o.priority = 0;
  o.cpu = 1023;
  const Status refused = probe_realtime(o);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.code(), ErrorCode::kSystem);
  EXPECT_EQ(refused.message().rfind("CPU affinity to CPU 1023 refused: ", 0), 0u)
      << refused.message();
  EXPECT_NE(refused.message().find("[cycle] rt_cpu"), std::string::npos) << refused.message();
  o.cpu = -1;
  const Status nothing_asked = probe_realtime(o);
  EXPECT_TRUE(nothing_asked) << nothing_asked.message();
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
