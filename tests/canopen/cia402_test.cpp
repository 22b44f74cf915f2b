// CiA 402 statusword decoding and the master-side state machine: enable sequence with the target
// seeded from the actual position, disable, quick stop, fault reset edge, timeouts with reasons.
#include "gantry/canopen/cia402.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace gantry::canopen {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(Statusword, DecodesEveryStateOfTheTable) {
  EXPECT_EQ(decode_statusword(0x0000), Cia402State::kNotReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x0040), Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(decode_statusword(0x0021), Cia402State::kReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x0023), Cia402State::kSwitchedOn);
  EXPECT_EQ(decode_statusword(0x0027), Cia402State::kOperationEnabled);
  EXPECT_EQ(decode_statusword(0x0007), Cia402State::kQuickStopActive);
  EXPECT_EQ(decode_statusword(0x000F), Cia402State::kFaultReactionActive);
  EXPECT_EQ(decode_statusword(0x0008), Cia402State::kFault);
}

TEST(Statusword, IgnoresBitsOutsideTheMask) {
  // Voltage enabled (4), warning (7), remote (9), target reached (10), CSP bits 12/13.
  EXPECT_EQ(decode_statusword(0x3637), Cia402State::kOperationEnabled);
  EXPECT_EQ(decode_statusword(0x0250), Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(decode_statusword(0x0231), Cia402State::kReadyToSwitchOn);
  EXPECT_EQ(decode_statusword(0x0288), Cia402State::kFault);
  EXPECT_EQ(decode_statusword(0x0217), Cia402State::kQuickStopActive);
  EXPECT_EQ(decode_statusword(0x0061), Cia402State::kUnknown);  // not in the table
}

struct DriveFixture : ::testing::Test {
  Cia402Config config{500 * kMs, 2000 * kMs, 1000 * kMs, 2};
  Cia402Drive drive{4, config};
  EventQueue<32> events;
  std::int64_t now = 0;

  void feed(std::uint16_t sw, std::int32_t actual = 5000) {
    drive.on_feedback({sw, actual}, now, events);
  }
  std::uint16_t step() { return drive.step(now, events); }
  std::vector<EventKind> kinds() {
    std::vector<EventKind> k;
    while (auto e = events.pop()) k.push_back(e->kind);
    return k;
  }
};

TEST_F(DriveFixture, EnableSequenceAndTargetSeededFromActual) {
  feed(0x0240, 71234);
  drive.enable(now);
  EXPECT_EQ(step(), controlword::kShutdown);
  now += kMs;
  feed(0x0221, 71234);
  EXPECT_EQ(step(), controlword::kSwitchOn);
  now += kMs;
  feed(0x0223, 71240);  // the axis drifted a little before the power stage holds it
  EXPECT_EQ(step(), controlword::kEnableOperation);
  EXPECT_EQ(drive.hold_target(), 71240);  // the 0x0F cycle carries the actual position
  EXPECT_EQ(drive.request_status(), RequestStatus::kRunning);
  now += kMs;
  feed(0x1237, 71240);
  EXPECT_EQ(step(), controlword::kEnableOperation);
  EXPECT_EQ(drive.request_status(), RequestStatus::kDone);
  EXPECT_TRUE(drive.operation_enabled());
  auto k = kinds();
  ASSERT_FALSE(k.empty());
  EXPECT_EQ(k.back(), EventKind::kStateMachineDone);
}

TEST_F(DriveFixture, LeavingOperationEnabledByItselfIsReported) {
  feed(0x0223);
  drive.enable(now);
  step();
  feed(0x0237);
  step();
  ASSERT_EQ(drive.request_status(), RequestStatus::kDone);
  kinds();
  // The drive's own quick stop (it lost the master's heartbeat), then switch on disabled.
  feed(0x0217);
  auto k = kinds();
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0], EventKind::kLeftOperationEnabled);
  feed(0x0240);
  EXPECT_TRUE(kinds().empty()) << "reported once, when it left operation enabled";
}

TEST_F(DriveFixture, LeavingOperationEnabledWhenAskedOrInFaultIsNoSuchEvent) {
  for (const Cia402Request r : {Cia402Request::kDisable, Cia402Request::kQuickStop}) {
    feed(0x0223);
    drive.enable(now);
    step();
    feed(0x0237);
    step();
    drive.request(r, now);
    feed(r == Cia402Request::kDisable ? 0x0231 : 0x0217);
    for (const EventKind k : kinds()) EXPECT_NE(k, EventKind::kLeftOperationEnabled);
  }
  feed(0x0223);
  drive.enable(now);
  step();
  feed(0x0237);
  step();
  kinds();
  feed(0x021F);  // fault reaction: reported as a drive fault, not twice
  const auto k = kinds();
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0], EventKind::kDriveFault);
}

TEST_F(DriveFixture, HoldTargetFreezesOnceEnabled) {
  feed(0x0223, 100);
  feed(0x0027, 100);
  feed(0x0027, 150);  // moving under the master's targets: hold_target is not chased
  EXPECT_EQ(drive.hold_target(), 100);
}

TEST_F(DriveFixture, HoldTargetIsReseededWhenFeedbackResumes) {
  feed(0x0223, 100);
  feed(0x0027, 100);
  feed(0x0027, 700);
  drive.invalidate_feedback(now, events);
  feed(0x0027, 900);  // still enabled after the gap, somewhere else
  EXPECT_EQ(drive.hold_target(), 900);
}

TEST_F(DriveFixture, EnableTimesOutWithAReason) {
  feed(0x0240);
  drive.enable(now);
  step();
  now += 400 * kMs;
  feed(0x0240);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kRunning);
  now += 101 * kMs;
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  const std::string why = drive.failure_reason();
  EXPECT_NE(why.find("node 4 enable"), std::string::npos) << why;
  EXPECT_NE(why.find("switch on disabled"), std::string::npos) << why;
  EXPECT_NE(why.find("0x0006"), std::string::npos) << why;
  auto k = kinds();
  ASSERT_FALSE(k.empty());
  EXPECT_EQ(k.back(), EventKind::kStateMachineFailed);
}

TEST_F(DriveFixture, EachTransitionGetsItsOwnTimeout) {
  feed(0x0240);
  drive.enable(now);
  step();
  now += 450 * kMs;
  feed(0x0221);  // progress restarts the clock
  step();
  now += 450 * kMs;
  feed(0x0221);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kRunning);
  now += 51 * kMs;
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  EXPECT_NE(std::string(drive.failure_reason()).find("ready to switch on"), std::string::npos);
}

TEST_F(DriveFixture, EnableFromFaultIsRefused) {
  feed(0x0008);
  drive.enable(now);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  EXPECT_NE(std::string(drive.failure_reason()).find("fault reset"), std::string::npos);
}

TEST_F(DriveFixture, EnableWithoutFeedbackWaitsThenFails) {
  drive.enable(now);
  EXPECT_EQ(step(), controlword::kDisableVoltage);
  now += 501 * kMs;
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  EXPECT_NE(std::string(drive.failure_reason()).find("no statusword"), std::string::npos);
}

TEST_F(DriveFixture, EnableLeavesQuickStopThroughSwitchOnDisabled) {
  feed(0x0007);
  drive.enable(now);
  EXPECT_EQ(step(), controlword::kDisableVoltage);
  feed(0x0240);
  EXPECT_EQ(step(), controlword::kShutdown);
}

TEST_F(DriveFixture, FaultResetIsARisingEdgeHeldForTheConfiguredCycles) {
  feed(0x0027);
  drive.enable(now);
  step();  // 0x0F, bit 7 low
  feed(0x0008);
  drive.fault_reset(now);
  std::vector<std::uint16_t> cws;
  for (int i = 0; i < 3; ++i) {
    now += kMs;
    cws.push_back(step());
  }
  EXPECT_EQ(cws, (std::vector<std::uint16_t>{0x80, 0x80, 0x00}));
  EXPECT_EQ(drive.request_status(), RequestStatus::kRunning);
  feed(0x0240);
  now += kMs;
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kDone);
}

TEST_F(DriveFixture, FaultResetWhileBit7IsHighStartsWithALowCycle) {
  feed(0x0008);
  drive.fault_reset(now);
  EXPECT_EQ(step(), 0x80);
  drive.fault_reset(now);  // asked again while bit 7 is still high
  EXPECT_EQ(step(), 0x00);
  EXPECT_EQ(step(), 0x80);
}

TEST_F(DriveFixture, FaultResetTimesOutWhenTheFaultStays) {
  feed(0x0008);
  drive.fault_reset(now);
  for (int i = 0; i < 3; ++i) step();
  now += 1001 * kMs;
  feed(0x0008);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  EXPECT_NE(std::string(drive.failure_reason()).find("stayed in fault"), std::string::npos);
}

TEST_F(DriveFixture, FaultResetWithoutFaultIsDoneAtOnce) {
  feed(0x0240);
  drive.fault_reset(now);
  EXPECT_EQ(step(), 0x00);
  EXPECT_EQ(drive.request_status(), RequestStatus::kDone);
}

TEST_F(DriveFixture, QuickStopAndDisable) {
  feed(0x0027);
  drive.quick_stop(now);
  EXPECT_EQ(step(), controlword::kQuickStop);
  feed(0x0007);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kDone);

  feed(0x0027);
  drive.disable(now);
  EXPECT_EQ(step(), controlword::kShutdown);
  feed(0x0021);
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kDone);
}

TEST_F(DriveFixture, QuickStopHasItsOwnLongerTimeout) {
  feed(0x0027);
  drive.quick_stop(now);
  step();
  now += 1500 * kMs;  // longer than a transition, shorter than the quick stop limit
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kRunning);
  now += 501 * kMs;
  step();
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
}

TEST_F(DriveFixture, FaultAndFollowingErrorAreReportedOnce) {
  feed(0x0027);
  feed(0x2027);  // following error bit rises
  feed(0x2027);
  feed(0x000F);  // fault reaction
  feed(0x0008);  // fault: same fault, no second event
  std::vector<Event> got;
  while (auto e = events.pop()) got.push_back(*e);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].kind, EventKind::kFollowingError);
  EXPECT_EQ(got[1].kind, EventKind::kDriveFault);
  EXPECT_EQ(got[1].node, 4);
  EXPECT_EQ(got[1].code, 0x000Fu);
}

TEST_F(DriveFixture, StaleFeedbackFailsTheRunningRequest) {
  feed(0x0240);
  drive.enable(now);
  step();
  drive.invalidate_feedback(now, events);
  EXPECT_EQ(drive.request_status(), RequestStatus::kFailed);
  EXPECT_FALSE(drive.has_feedback());
  EXPECT_EQ(drive.state(), Cia402State::kUnknown);
  EXPECT_NE(std::string(drive.failure_reason()).find("stale"), std::string::npos);
}

}  // namespace
}  // namespace gantry::canopen
