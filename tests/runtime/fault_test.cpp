// Faults on the whole stack, in-process: gantryd's System (RT loop, planner, controller) with
// simulated drives whose faults are injected mid-job. Each case checks the reaction (ErrorStop
// with the cause, the other axes brought to rest on a ramp, never a jump) and its time bound.

#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "../support/setpoint_checks.hpp"
#include "gantry/job_file.hpp"
#include "gantry/runtime/system.hpp"
#include "gantry/sampling.hpp"
#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

// At 1 ms cycles no axis may move more than v_max * dt between two targets (225 mm/s: 0.225 mm),
// plus one count of rounding.
constexpr double kMaxStepMm = 0.225 * 1.01 + 0.001;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

void expect_controlled_stop_of_others(Gantry& g, int faulted, std::size_t from) {
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0)) << "still moving";
  g.run_for(0.2);
  for (int d = 0; d < 3; ++d) {
    if (d == faulted) continue;
    const auto [step, rest] = g.targets_after(d, from);
    EXPECT_LE(step, kMaxStepMm) << "drive " << d + 1 << " target jumped";
    EXPECT_TRUE(rest) << "drive " << d + 1 << " not at rest after the stop";
  }
}

TEST(Faults, HeartbeatLostMidJob) {
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t from = g.record_size(0);
  const auto t0 = Clock::now();
  g.sim().with_drives(
      [](sim::Network& n, can::FrameSink&) { n.find(2)->set_heartbeat_stopped(true); });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  // Three missed heartbeats of 100 ms, plus up to one period of slack.
  EXPECT_LT(seconds_since(t0), 0.6);
  EXPECT_EQ(static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load()),
            canopen::EventKind::kHeartbeatLost);
  EXPECT_EQ(g.sys().shared().fault_node.load(), 2u);
  expect_controlled_stop_of_others(g, 1, from);
  // DONE faulted says how long the job moved (1.5 s in, plus the time to detect), not 0.
  const auto dones = g.replies_of<proto::Done>();
  ASSERT_EQ(dones.size(), 1u);
  EXPECT_EQ(dones[0].outcome, proto::Outcome::kFaulted);
  EXPECT_GE(dones[0].elapsed_ms, 1500u);
  EXPECT_LE(dones[0].elapsed_ms, 2500u);
}

TEST(Faults, DriveFaultWithEmcyMidJob) {
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t from = g.record_size(0);
  const auto t0 = Clock::now();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(3)->inject_fault(0x2310, monotonic_now_ns(), out);  // over current
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  EXPECT_LT(seconds_since(t0), 0.2);  // the EMCY / statusword arrive within a few cycles
  const auto kind = static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load());
  EXPECT_TRUE(kind == canopen::EventKind::kDriveFault || kind == canopen::EventKind::kEmcy)
      << canopen::to_string(kind);
  EXPECT_EQ(g.sys().shared().fault_node.load(), 3u);
  expect_controlled_stop_of_others(g, 2, from);
}

TEST(Faults, FaultNamesTheAxisOfTheNodeAndTheEmcyCode) {
  // Drives on nodes 4-6: an EMCY 0x8611 (following error) from node 6 is axis z, and the FAULT
  // detail is that EMCY code (docs/job-protocol.md), not the statusword.
  Gantry g(config_on_nodes_4_to_6());
  g.start_moving();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(6)->inject_fault(0x8611, monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  g.run_for(0.05);
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].job, 1);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kDriveFault);
  EXPECT_EQ(faults[0].axis, 2) << "node 6 is axis z";
  EXPECT_EQ(faults[0].detail, 0x8611u);
  EXPECT_EQ(g.sys().shared().fault_node.load(), 6u);
}

TEST(Faults, AResetWithNoFaultDoesNotMakeTheNextFaultCountTwice) {
  // RESET in Standstill clears nothing; the next fault must still be one FAULT frame, not two
  // (a pending clear once made the controller take it as cleared and report it again).
  Gantry g(config_with({}));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  g.sys().controller().command(proto::Reset{});
  g.run_for(0.1);
  g.submit_example();
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().commanded.read().index > 1000; }, 10.0));
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(3)->inject_fault(0x2310, monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  g.run_for(0.3);
  EXPECT_EQ(g.replies_of<proto::Fault>().size(), 1u);
}

TEST(Faults, DriveFaultThenResetRecovers) {
  // RESET posts the fault reset edge and, with power requested, the enable: the enable must wait
  // for the reset to end, or it replaces it and fails on a drive still in fault.
  Gantry g(config_with({}));
  g.start_moving();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(3)->inject_fault(0x2310, monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  g.run_for(0.1);  // the drive's fault reaction is over: it is in fault
  g.sys().controller().command(proto::Reset{});
  EXPECT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0))
      << "state " << proto::to_string(g.state());
}

TEST(Faults, DriveQuickStopsByItselfMidJob) {
  // Drive 2 is given a consumer time (0x1016) below the master's heartbeat period: it declares
  // the master lost and quick-stops by itself (0x6007), without a fault and without being asked,
  // as a drive does when the master stalls longer than its consumer time.
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t from = g.record_size(0);
  const auto t0 = Clock::now();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    can::Frame w;  // SDO expedited download, 4 bytes: 0x1016:01 = master 0x7F, 1 ms
    w.id = 0x602;
    w.len = 8;
    w.data = {0x23, 0x16, 0x10, 0x01, 0x01, 0x00, 0x7F, 0x00};
    n.find(2)->handle(w, monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0))
      << "the drive left operation enabled and nothing stopped the job";
  EXPECT_LT(seconds_since(t0), 0.5);
  EXPECT_EQ(static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load()),
            canopen::EventKind::kLeftOperationEnabled);
  EXPECT_EQ(g.sys().shared().fault_node.load(), 2u);
  EXPECT_EQ(g.sys().controller().group().status().last_fault,
            static_cast<std::uint8_t>(proto::FaultCode::kEnableFailed));
  expect_controlled_stop_of_others(g, 1, from);
}

TEST(Faults, ResetDuringTheStopRampWaitsForItsEnd) {
  // RESET and POWER on sent at once when the FAULT comes, while the others still brake: the drive
  // that quick-stopped by itself must not be enabled into the rest of that ramp (planned from where
  // the axes were before the fault): its targets would jump to it.
  Gantry g(config_with({}));
  g.start_moving();
  std::size_t from[3];
  for (int d = 0; d < 3; ++d) from[d] = g.record_size(d);
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    can::Frame w;  // 0x1016:01 = master 0x7F, 1 ms: drive 2 loses the master and quick-stops
    w.id = 0x602;
    w.len = 8;
    w.data = {0x23, 0x16, 0x10, 0x01, 0x01, 0x00, 0x7F, 0x00};
    n.find(2)->handle(w, monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  ASSERT_TRUE(g.sys().shared().moving.load()) << "the stop ramp should still be running";
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    // Drive 2 back to the configured consumer time, then RESET and POWER on on the job id.
    can::Frame w;
    w.id = 0x602;
    w.len = 8;
    w.data = {0x23, 0x16, 0x10, 0x01, 0x2C, 0x01, 0x7F, 0x00};  // 300 ms
    n.find(2)->handle(w, monotonic_now_ns(), out);
    can::Frame reset;
    reset.id = 0x680;
    reset.len = 1;
    reset.data[0] = 0x44;
    out.push(reset);
    can::Frame power;
    power.id = 0x680;
    power.len = 2;
    power.data[0] = 0x46;
    power.data[1] = 0x01;
    out.push(power);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0))
      << "state " << proto::to_string(g.state());
  g.run_for(0.3);
  // Steps between targets the drives followed; a target a drive did not follow (it stood in
  // quick stop or switch on disabled) moves nothing, and the master sends its actual position.
  std::lock_guard lock(g.sim().mutex());
  for (int d = 0; d < 3; ++d) {
    const auto& rec = g.sim().network().drives()[d]->record().samples();
    double step = 0.0;
    for (std::size_t i = from[d] + 1; i < rec.size(); ++i) {
      if (!rec[i].followed) continue;
      // Enabled again: the first target it follows is where it stands.
      const double ref = rec[i - 1].followed ? rec[i - 1].target : rec[i].actual;
      step = std::max(step, std::abs(rec[i].target - ref) / 1000.0);
    }
    EXPECT_LE(step, kMaxStepMm) << "drive " << d + 1 << " target jumped";
    EXPECT_TRUE(rec.back().followed) << "drive " << d + 1 << " not enabled again";
  }
}

TEST(Faults, TpdosStop) {
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t from = g.record_size(0);
  const auto t0 = Clock::now();
  g.sim().with_drives([](sim::Network& n, can::FrameSink&) { n.find(1)->set_tpdo_dropped(true); });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  EXPECT_LT(seconds_since(t0), 0.3);  // 100 silent cycles of 1 ms, plus scheduling slack
  EXPECT_EQ(static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load()),
            canopen::EventKind::kTpdoSilence);
  EXPECT_EQ(g.sys().shared().fault_node.load(), 1u);
  expect_controlled_stop_of_others(g, 0, from);
}

TEST(Faults, FollowingErrorBeyondTheWindow) {
  // The simulated axes lag a few mm at speed: a 0.5 mm window is left during the move.
  Gantry g(config_with({{"following_error_mm", "0.5"}}));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  g.submit_example();
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 8.0));
  const auto kind = static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load());
  EXPECT_TRUE(kind == canopen::EventKind::kFollowingError ||
              kind == canopen::EventKind::kDriveFault)
      << canopen::to_string(kind);
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
}

TEST(Faults, BusOffMidJobIsAFaultAndResetRestartsTheDrives) {
  // The controller goes bus-off for 100 ms (as with restart-ms 100) while the job moves: no frame
  // gets through, nothing the master knew about the drives holds. FAULT bus_off, ErrorStop, the
  // job DONE faulted; no SYNC until RESET has booted the lost drives again.
  Gantry g(config_with({}));
  g.start_moving();
  const auto t0 = Clock::now();
  can::InProcessNetwork& net = *g.sys().network();
  net.hold(true);
  net.inject_event({can::BusEventKind::kBusOff, 0x40, 0});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0))
      << "bus-off did not stop the job";
  EXPECT_LT(seconds_since(t0), 0.1);
  g.run_for(0.1);
  net.hold(false);
  net.inject_event({can::BusEventKind::kRestarted, 0x100, 0});
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  g.run_for(0.3);
  EXPECT_EQ(static_cast<canopen::EventKind>(g.sys().shared().fault_kind.load()),
            canopen::EventKind::kBusOff);
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kBusOff);
  EXPECT_EQ(faults[0].axis, 0xFF) << "a bus-off names no single axis";
  EXPECT_EQ(faults[0].job, 1);
  const auto dones = g.replies_of<proto::Done>();
  ASSERT_EQ(dones.size(), 1u);
  EXPECT_EQ(dones[0].outcome, proto::Outcome::kFaulted);
  // The drives hold where they were (lost, not driven on): no SYNC while in ErrorStop.
  std::uint64_t syncs[3];
  {
    std::lock_guard lock(g.sim().mutex());
    for (int d = 0; d < 3; ++d) syncs[d] = g.sim().network().drives()[d]->sync_count();
  }
  g.run_for(0.2);
  {
    std::lock_guard lock(g.sim().mutex());
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(g.sim().network().drives()[d]->sync_count(), syncs[d])
          << "drive " << d + 1 << " got SYNCs after the bus-off";
    }
  }
  g.sys().controller().command(proto::Reset{});
  EXPECT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0))
      << "state " << proto::to_string(g.state());
  g.submit_short_move(2);
  EXPECT_TRUE(g.run_until([&] { return g.replies_of<proto::Done>().size() == 2; }, 10.0));
  EXPECT_EQ(g.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
}

TEST(Faults, ErrorPassiveLongerThanTheBoundIsAFault) {
  Gantry g(config_with({{"error_passive_ms", "200"}}));
  g.start_moving();
  const auto t0 = Clock::now();
  g.sys().network()->inject_event({can::BusEventKind::kErrorPassive, 0x20, 0});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  EXPECT_GE(seconds_since(t0), 0.2);
  EXPECT_LT(seconds_since(t0), 0.4);
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kBusOff);
  EXPECT_EQ(faults[0].detail, 1u) << "detail 1: error passive too long";
  expect_controlled_stop_of_others(g, -1, 0);
}

TEST(Faults, ErrorPassiveThatEndsInTimeIsNoFault) {
  Gantry g(config_with({{"error_passive_ms", "200"}}));
  g.start_moving();
  g.sys().network()->inject_event({can::BusEventKind::kErrorPassive, 0x20, 0});
  g.run_for(0.1);
  g.sys().network()->inject_event({can::BusEventKind::kErrorWarning, 0x04, 0});
  g.run_for(0.3);
  EXPECT_NE(g.state(), motion::State::kErrorStop);
}

TEST(Faults, PlannerStallEndsTheJobOnAJerkLimitedRampAndIsAFault) {
  // The planner thread stalls longer than the 250 ms of setpoints queued ahead: the ring runs
  // dry at speed. The loop stops the axes on its own ramp within v, a, j (never a hold from
  // speed), FAULT setpoint_underrun, DONE faulted; the late rest of the job is never sent; RESET,
  // and a job completes.
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t from = g.record_size(0);
  g.sys().streamer().post_stall(600);
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0))
      << "the underrun was not a fault";
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  g.run_for(0.8);  // the planner wakes up and queues the rest: dropped
  EXPECT_GT(g.sys().shared().underruns.load(), 0u);
  EXPECT_GT(g.sys().shared().discarded.load(), 0u);
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kSetpointUnderrun);
  EXPECT_EQ(faults[0].axis, 0xFF);
  const auto dones = g.replies_of<proto::Done>();
  ASSERT_EQ(dones.size(), 1u);
  EXPECT_EQ(dones[0].outcome, proto::Outcome::kFaulted);
  for (int d = 0; d < 3; ++d) {
    const auto [step, rest] = g.targets_after(d, from);
    EXPECT_LE(step, kMaxStepMm) << "drive " << d + 1 << " target jumped";
    EXPECT_TRUE(rest) << "drive " << d + 1 << " not at rest";
  }
  g.sys().controller().command(proto::Reset{});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0));
  g.submit_short_move(2);
  EXPECT_TRUE(g.run_until([&] { return g.replies_of<proto::Done>().size() == 2; }, 10.0));
  EXPECT_EQ(g.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
}

TEST(Faults, AStopRampThatCannotBePlannedQuickStopsTheDrivesAndLeavesStopping) {
  // STOP while moving, and no ramp can be planned: the drives' own quick stop (0x6040 = 0x02), the
  // group leaves Stopping for ErrorStop with FAULT stop_failed, and RESET brings it back.
  Gantry g(config_with({}), [](const CommandedState::Snapshot&) -> Result<Trajectory> {
    return Error{ErrorCode::kInfeasible, "the test's stop planner refuses"};
  });
  g.start_moving();
  g.sys().controller().command(proto::Stop{0});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0))
      << "stuck in " << proto::to_string(g.state());
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kStopFailed);
  // The drives' own view (the master belongs to the RT thread): out of operation enabled, on
  // their quick stop, none in fault.
  ASSERT_TRUE(g.run_until(
      [&] {
        std::lock_guard lock(g.sim().mutex());
        for (const auto& d : g.sim().network().drives()) {
          if (d->state() == sim::Cia402State::kOperationEnabled) return false;
        }
        return true;
      },
      2.0))
      << "the drives did not quick-stop";
  {
    std::lock_guard lock(g.sim().mutex());
    for (const auto& d : g.sim().network().drives()) {
      EXPECT_NE(d->state(), sim::Cia402State::kFault);
    }
  }
  EXPECT_FALSE(g.sys().shared().moving.load());
  g.run_for(0.5);
  for (const auto& f : g.replies_of<proto::Fault>()) {
    EXPECT_EQ(f.code, proto::FaultCode::kStopFailed)
        << "a second fault followed: " << proto::to_string(f.code) << " axis " << int(f.axis)
        << " detail " << f.detail;
  }
  g.sys().controller().command(proto::Reset{});
  EXPECT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0))
      << "state " << proto::to_string(g.state());
}

TEST(Faults, ADriveBackWithAnotherPositionIsNotEnabledUntilResetAgain) {
  // Drive 2 reboots mid-job and comes back 50 mm off (an incremental encoder at a new reference).
  // RESET boots it again, but its position is not where it was last known, and a lost drive
  // cannot have moved: it is not enabled, FAULT implausible_position names axis y and the
  // distance. A second RESET is the operator's word that the axes stand where they say.
  Gantry g(config_with({}));
  g.start_moving();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(2)->set_position_offset(50'000);  // counts: 50 mm
    n.find(2)->start(monotonic_now_ns(), out);
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  g.sys().controller().command(proto::Reset{});
  ASSERT_TRUE(g.run_until([&] { return g.replies_of<proto::Fault>().size() == 2; }, 10.0))
      << "the rebooted drive was enabled at a position 50 mm from the last known";
  const auto f = g.replies_of<proto::Fault>().back();
  EXPECT_EQ(f.code, proto::FaultCode::kImplausiblePosition);
  EXPECT_EQ(f.axis, 1);
  EXPECT_NEAR(f.detail, 50'000.0, 5'000.0) << "um";
  g.run_for(0.3);
  EXPECT_EQ(g.state(), motion::State::kErrorStop);
  {
    std::lock_guard lock(g.sim().mutex());
    EXPECT_NE(g.sim().network().find(2)->state(), sim::Cia402State::kOperationEnabled);
  }
  g.sys().controller().command(proto::Reset{});
  EXPECT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 5.0))
      << "state " << proto::to_string(g.state());
}

TEST(Jobs, ACyclicJobAwayFromTheGantryMovesToItsFirstViaPointFirst) {
  // A cyclic job cannot start with the current position put in front of it (the cycle would no
  // longer end where it starts): the gantry first moves to the job's first via point on an
  // approach of its own, from rest to rest, jerk-continuous into the first cycle; then the
  // cycles run as planned. Every setpoint is checked against the limits (the destructor).
  Gantry g(config_with({}));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  proto::BusJob bj;
  bj.id = 5;
  bj.start_when_planned = true;
  bj.request.method = Method::k5455;
  bj.request.repetitions = 2;
  bj.request.via_points.resize(5, 3);
  bj.request.via_points << 150, 100, 50, 200, 100, 60, 200, 150, 60, 150, 150, 50, 150, 100, 50;
  bj.request.limits = g.sys().config().machine().limits;
  g.sys().controller().submit_job(std::move(bj));
  ASSERT_TRUE(g.run_until(
      [&] {
        const auto p = g.replies_of<proto::PlanResult>();
        return !g.replies_of<proto::Done>().empty() ||
               (!p.empty() && p[0].result != proto::ProtocolError::kOk);
      },
      30.0));
  const auto plans = g.replies_of<proto::PlanResult>();
  ASSERT_EQ(plans.size(), 1u);
  EXPECT_EQ(plans[0].result, proto::ProtocolError::kOk) << proto::to_string(plans[0].result);
  EXPECT_EQ(g.replies_of<proto::Done>()[0].outcome, proto::Outcome::kCompleted);
  // It ends on the cycle's point, and passed it on the way: the approach ended there.
  const auto end = g.sys().shared().commanded.read();
  EXPECT_NEAR(end.position[0], 150.0, 1e-6);
  EXPECT_NEAR(end.position[1], 100.0, 1e-6);
  EXPECT_NEAR(end.position[2], 50.0, 1e-6);
}

TEST(Jobs, ProgressNeverCarriesTheJobBeforeUnderTheNextId) {
  // Jobs queued back to back, each starting by itself when planned, PROGRESS every 10 ms: a
  // PROGRESS of a job that has not yet put a setpoint on the bus says 0, never the 100 % and the
  // elapsed time of the job before; per job, percent and elapsed only grow.
  Gantry g(config_with({{"status_period_ms", "10"}}));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  for (std::uint8_t id = 11; id <= 14; ++id) g.submit_short_move(id);
  ASSERT_TRUE(g.run_until([&] { return g.replies_of<proto::Done>().size() == 4; }, 30.0));
  std::map<int, proto::Progress> last;
  for (const auto& p : g.replies_of<proto::Progress>()) {
    if (auto it = last.find(p.job); it != last.end()) {
      EXPECT_GE(p.percent, it->second.percent) << "job " << int(p.job);
      EXPECT_GE(p.elapsed_ms, it->second.elapsed_ms) << "job " << int(p.job);
    }
    last[p.job] = p;
  }
  EXPECT_EQ(last.size(), 4u);
  for (const auto& d : g.replies_of<proto::Done>()) {
    EXPECT_EQ(d.outcome, proto::Outcome::kCompleted);
    EXPECT_LE(last[d.job].elapsed_ms, d.elapsed_ms + 20) << "job " << int(d.job);
  }
}

// Every setpoint the loop took from the ring for `job`, against the plan it was sampled from: p,
// v, a and j at the sample's time (1e-9 relative to the plan's scale).
void expect_setpoints_follow(const std::vector<SentSetpoint>& trace, std::uint32_t job,
                             const Trajectory& plan, double period) {
  const std::size_t count = sample_count(plan.duration(), period);
  std::size_t seen = 0;
  for (const SentSetpoint& e : trace) {
    const Setpoint& s = e.setpoint;
    if (!e.from_ring || s.job_id != job || (s.flags & kStopRamp)) continue;
    ++seen;
    const double t = sample_time(s.index, plan.duration(), period);
    for (int a = 0; a < plan.axes(); ++a) {
      const AxisState want = plan.state(a, t);
      EXPECT_NEAR(s.position[a], want.p, 1e-9 * (1.0 + std::abs(want.p))) << job << " " << s.index;
      EXPECT_NEAR(s.velocity[a], want.v, 1e-9 * (1.0 + std::abs(want.v))) << job << " " << s.index;
      EXPECT_NEAR(s.acceleration[a], want.a, 1e-9 * (1.0 + std::abs(want.a)))
          << job << " " << s.index;
      EXPECT_NEAR(s.jerk[a], want.j, 1e-9 * (1.0 + std::abs(want.j))) << job << " " << s.index;
    }
  }
  EXPECT_EQ(seen, count) << "job " << job;
}

TEST(Jobs, ABufferedJobFollowsTheOneAheadInTheNextCycle) {
  // PLCopen "buffered": job 2 is committed while job 1 moves; it is planned from where job 1
  // ends and its first setpoint goes out in the cycle after job 1's last: no idle cycle. DONE of
  // job 1 carries its own duration, job 2's elapsed time counts from its own first setpoint, and
  // every setpoint of both is the plan's (p, v, a, j) and within the limits (the destructor).
  Gantry g(config_with({{"status_period_ms", "10"}}));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  g.submit_example();
  ASSERT_TRUE(g.run_until([&] { return g.sys().shared().commanded.read().index > 100; }, 10.0));
  const auto first = g.sys().streamer().last_started();
  ASSERT_TRUE(first);
  g.submit_short_move(2);
  ASSERT_TRUE(g.run_until([&] { return g.replies_of<proto::Done>().size() == 2; }, 30.0));
  const auto second = g.sys().streamer().last_started();
  ASSERT_TRUE(second);
  const auto done = g.replies_of<proto::Done>();
  // DONE completed carries the last setpoint's index x period: the duration rounded up to a cycle.
  ASSERT_EQ(done[0].job, 1);
  EXPECT_EQ(done[0].outcome, proto::Outcome::kCompleted);
  EXPECT_NEAR(done[0].elapsed_ms, first->duration() * 1000.0, 1.0);
  EXPECT_EQ(done[1].job, 2);
  EXPECT_EQ(done[1].outcome, proto::Outcome::kCompleted);
  EXPECT_NEAR(done[1].elapsed_ms, second->duration() * 1000.0, 1.0);
  EXPECT_EQ(g.sys().controller().buffered_idle_cycles(), std::vector<std::int64_t>{0});
  g.run_for(0.05);
  g.drain();
  const auto& trace = g.trace();
  // In the trace (one entry per cycle): job 1's last setpoint, then at once job 2's first.
  std::size_t last1 = trace.size();
  for (std::size_t i = 0; i < trace.size(); ++i) {
    const Setpoint& s = trace[i].setpoint;
    if (trace[i].from_ring && s.job_id == 1 && (s.flags & kLastOfJob)) last1 = i;
  }
  ASSERT_LT(last1 + 1, trace.size());
  const SentSetpoint& next = trace[last1 + 1];
  EXPECT_TRUE(next.from_ring);
  EXPECT_EQ(next.setpoint.job_id, 2u);
  EXPECT_TRUE(next.setpoint.flags & kFirstOfJob);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(next.setpoint.position[a], trace[last1].setpoint.position[a], 1e-9) << a;
  }
  expect_setpoints_follow(trace, 1, *first, g.sys().period_s());
  expect_setpoints_follow(trace, 2, *second, g.sys().period_s());
  // PROGRESS of job 2 never carried job 1's time.
  for (const auto& p : g.replies_of<proto::Progress>()) {
    if (p.job == 2) {
      EXPECT_LE(p.elapsed_ms, done[1].elapsed_ms + 20);
    }
  }
}

TEST(Jobs, TheDaemonsOwnCommandsSendNoAccepted) {
  // SIGTERM's ABORT and POWER off come from the daemon itself: no ACCEPTED for commands nobody
  // sent; the DONE of the job they end does go out, with its real elapsed time.
  Gantry g(config_with({}));
  g.start_moving();
  const std::size_t before = g.replies().size();
  g.sys().controller().own_command(proto::Abort{0});
  ASSERT_TRUE(g.run_until([&] { return !g.replies_of<proto::Done>().empty(); }, 5.0));
  g.sys().controller().own_command(proto::Power{false});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kDisabled; }, 5.0));
  g.run_for(0.05);
  for (std::size_t i = before; i < g.replies().size(); ++i) {
    EXPECT_FALSE(std::holds_alternative<proto::Accepted>(g.replies()[i]))
        << "an ACCEPTED for the daemon's own command";
  }
  const auto done = g.replies_of<proto::Done>()[0];
  EXPECT_EQ(done.outcome, proto::Outcome::kAborted);
  EXPECT_GE(done.elapsed_ms, 1500u) << "the job moved 1.5 s and then stopped on its ramp";
}

TEST(Faults, AFloodOfErrorFramesIsAFewLinesWithCounts) {
  // 600 error frames of one kind (error warning) in 0.3 s: five lines in the first second, the
  // rest counted and said in a summary once the second is over.
  std::ostringstream text;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(text);
  auto log = std::make_shared<spdlog::logger>("fault_test_flood", sink);
  Gantry g(config_with({}), {}, log);
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  for (int burst = 0; burst < 20; ++burst) {
    for (int i = 0; i < 30; ++i) {
      g.sys().network()->inject_event({can::BusEventKind::kErrorWarning, 0x04, 0});
    }
    g.run_for(0.015);
  }
  g.run_for(1.2);
  sink->flush();
  const std::string all = text.str();
  std::size_t lines = 0, at = 0;
  while ((at = all.find("CAN bus event error_warning", at)) != std::string::npos) ++lines, ++at;
  EXPECT_GE(lines, 5u);
  EXPECT_LE(lines, 10u) << all.substr(0, 2000);
  const auto summary = all.find("held back in the last second");
  ASSERT_NE(summary, std::string::npos) << "no summary of the lines held back";
  EXPECT_EQ(g.state(), motion::State::kStandstill) << "error warning is no fault";
}

TEST(Faults, MasterGoneDrivesQuickStopOnTheirOwn) {
  // The master dies (its loop stops: no more heartbeat, SYNC or RPDOs) while the drives follow;
  // each drive's consumer heartbeat (0x1016, 300 ms) expires and 0x6007 makes it quick-stop.
  Gantry g(config_with({}));
  g.start_moving();
  g.sys().stop();  // the daemon is gone; the simulated drives keep running below
  g.sim().run_thread(100'000);
  const auto t0 = Clock::now();
  bool stopped = false;
  while (seconds_since(t0) < 2.0 && !stopped) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::lock_guard lock(g.sim().mutex());
    stopped = true;
    for (const auto& d : g.sim().network().drives()) {
      stopped &= d->state() != sim::Cia402State::kOperationEnabled;
    }
  }
  EXPECT_TRUE(stopped) << "drives still in operation enabled after the master vanished";
  EXPECT_LT(seconds_since(t0), 0.8);  // 300 ms consumer time plus the quick-stop reaction
  g.sim().stop_thread();
}

TEST(Faults, DrivesRebootMidJobThenResetRecovers) {
  Gantry g(config_with({}));
  g.start_moving();
  g.sim().with_drives([](sim::Network& n, can::FrameSink& out) {
    n.find(2)->start(monotonic_now_ns(), out);  // power cycle: boot-up, pre-operational
  });
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 2.0));
  ASSERT_TRUE(g.run_until([&] { return !g.sys().shared().moving.load(); }, 3.0));
  // RESET: the lost drive is booted and configured again; then POWER on enables all three.
  g.sys().controller().command(proto::Reset{});
  ASSERT_TRUE(g.run_until([&] { return g.state() != motion::State::kErrorStop; }, 2.0));
  g.sys().controller().command(proto::Power{true});
  const bool standstill =
      g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0);
  EXPECT_TRUE(standstill) << "state " << proto::to_string(g.state());
  if (!standstill) {
    for (int d = 0; d < 3; ++d) {
      const auto st = g.sys().master().status(d);
      std::cerr << "drive " << d + 1 << ": boot " << int(st.boot) << " cia402 "
                << canopen::to_string(st.state) << " lost " << st.lost << " fresh "
                << st.feedback_fresh << "\n";
    }
  }
}

// --- Homing (HOME, CiA 402 mode 6 in the simulated drives) ---------------------------------

// The demo configuration with homing keys for [axes.x] and require_homing on every axis.
cfg::Config config_homing(const std::string& x_keys) {
  std::string text = read(std::string(GANTRY_SOURCE_DIR) + "/examples/demo.toml");
  for (const char* axis : {"x", "y", "z"}) {
    const std::string table = std::string("[axes.") + axis + "]\n";
    const auto at = text.find(table) + table.size();
    text.insert(at, std::string("require_homing = true\n") + (axis[0] == 'x' ? x_keys : ""));
  }
  auto c = cfg::parse_config(text, "fault_test.toml");
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value().config;
}

std::vector<proto::Done> homing_dones(const Gantry& g) {
  std::vector<proto::Done> out;
  for (const auto& d : g.replies_of<proto::Done>()) {
    if (d.job == 0) out.push_back(d);
  }
  return out;
}

TEST(Homing, JobsRefusedUntilHomedThenHomeAllThenAJobWithoutAJump) {
  // x homes on its home switch (the simulated drive's is at 0 mm, where it stands), the home
  // position reading as 5 mm; y and z take their current position (35).
  Gantry g(
      config_homing("homing_method = 19\nhoming_speed_to_switch = 20\nhoming_speed_to_zero = 2\n"
                    "homing_acceleration = 200\nhome_offset_mm = 5\nhoming_timeout_s = 10\n"));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  g.submit_short_move(2);
  g.run_for(0.05);
  const auto refused = g.replies_of<proto::Rejected>();
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_EQ(refused[0].code, proto::ProtocolError::kNotHomed);
  EXPECT_EQ(refused[0].index, 0x07);  // every axis still to home

  const auto t0 = Clock::now();
  g.sys().controller().command(proto::Home{proto::kAllAxes});
  ASSERT_TRUE(g.run_until([&] { return !homing_dones(g).empty(); }, 10.0)) << "HOME never ended";
  EXPECT_LT(seconds_since(t0), 10.0);  // within homing_timeout_s
  EXPECT_EQ(homing_dones(g)[0].outcome, proto::Outcome::kCompleted);
  EXPECT_EQ(homing_dones(g)[0].home_axis, 0xFF);
  EXPECT_EQ(g.sys().controller().state(), motion::State::kStandstill);
  EXPECT_EQ(g.sys().shared().homed.load(), 0x07u);
  // The commanded state is the drives' new positions: x stopped just past its switch edge, which
  // now reads 5 mm (the final approach's stop overshoots by some 0.04 mm).
  const CommandedState::Snapshot c = g.sys().shared().commanded.read();
  EXPECT_NEAR(c.position[0], 5.0, 0.1);

  // A job now runs from there, no jump: the destructor checks every setpoint, and the targets
  // the x drive received from here on step by no more than the velocity limit allows.
  const std::size_t from = g.record_size(0);
  g.submit_short_move(3);
  ASSERT_TRUE(g.run_until(
      [&] {
        for (const auto& d : g.replies_of<proto::Done>()) {
          if (d.job == 3) return true;
        }
        return false;
      },
      15.0));
  EXPECT_EQ(g.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
  EXPECT_LE(g.targets_after(0, from).first, kMaxStepMm);
}

TEST(Homing, NotAttainedInTimeIsAFaultNamingTheAxisAndTheCause) {
  // The negative limit switch of the simulated x drive is 1000 mm away: 0.3 s are not enough.
  Gantry g(
      config_homing("homing_method = 17\nhoming_speed_to_switch = 20\nhoming_timeout_s = 0.3\n"));
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kStandstill; }, 10.0));
  const auto t0 = Clock::now();
  g.sys().controller().command(proto::Home{0});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kErrorStop; }, 3.0));
  EXPECT_LT(seconds_since(t0), 0.3 + 0.3);  // the timeout, plus a status period of slack
  const auto faults = g.replies_of<proto::Fault>();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].code, proto::FaultCode::kHomingFailed);
  EXPECT_EQ(faults[0].axis, 0);
  EXPECT_EQ(faults[0].detail, canopen::Homing::kTimedOut);
  ASSERT_EQ(homing_dones(g).size(), 1u);
  EXPECT_EQ(homing_dones(g)[0].outcome, proto::Outcome::kFaulted);
  EXPECT_EQ(g.sys().shared().homed.load() & 1u, 0u);
  // The drive is back in CSP once it has stopped on its homing deceleration (0.2 s from 20 mm/s),
  // holding where it stopped.
  g.run_for(1.0);
  std::lock_guard lock(g.sim().mutex());
  const sim::Drive& x = *g.sim().network().drives()[0];
  EXPECT_EQ(x.dictionary().get(canopen::od::kModesDisplay, 0), 8);
  EXPECT_EQ(x.dictionary().get(canopen::od::kControlword, 0) & 0x0010, 0);  // bit 4 low
}

}  // namespace
}  // namespace gantry::runtime
