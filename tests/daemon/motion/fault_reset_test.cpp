// The held-RESET rule (motion/fault_reset.hpp) through every case the housekeeping thread meets:
// which frames are held and in which state, when a held RESET is released (stop over, or held too
// long) and with what, and when a posted fault reset counts as done. In-process, no threads.

#include "gantry/motion/fault_reset.hpp"

#include <gtest/gtest.h>

#include "gantry/can/frame_text.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/ids.hpp"
#include "gantry/protocol/reply.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::motion {
namespace {

using Decision = FaultReset::Decision;

constexpr std::uint32_t kCommandId = 0x680;
constexpr std::int64_t kSecond = 1'000'000'000;

can::Frame command(const protocol::Command& c) { return protocol::encode_command(c, kCommandId); }

const State kEveryState[] = {State::kDisabled,       State::kStandstill,       State::kPlanning,
                             State::kDiscreteMotion, State::kContinuousMotion, State::kStopping,
                             State::kErrorStop,      State::kHoming,           State::kHeld,
                             State::kJogging};

TEST(FaultReset, ResetOutsideErrorStopIsTakenAtOnce) {
  for (const State s : kEveryState) {
    if (s == State::kErrorStop) continue;
    FaultReset rule;
    for (const bool stop : {false, true}) {
      EXPECT_EQ(rule.on_frame(command(protocol::Reset{}), Origin::kBus, s, stop, 0),
                Decision::kTake)
          << "state " << static_cast<int>(s) << " stop " << stop;
      EXPECT_FALSE(rule.holding());
    }
  }
}

TEST(FaultReset, ResetInErrorStopWithTheStopOverIsTakenAtOnce) {
  FaultReset rule;
  EXPECT_EQ(rule.on_frame(command(protocol::Reset{}), Origin::kBus, State::kErrorStop, false, 0),
            Decision::kTake);
  EXPECT_FALSE(rule.holding());
  EXPECT_FALSE(rule.release(false, 0).has_value());
}

TEST(FaultReset, OnlyResetIsHeldWhileTheFaultsStopRuns) {
  // ErrorStop takes STATUS_REQUEST, ABORT and POWER off while its ramp runs: none of them waits.
  FaultReset rule;
  for (const protocol::Command& c :
       {protocol::Command{protocol::StatusRequest{}}, protocol::Command{protocol::Abort{0}},
        protocol::Command{protocol::Power{false}}, protocol::Command{protocol::Stop{0}}}) {
    EXPECT_EQ(rule.on_frame(command(c), Origin::kBus, State::kErrorStop, true, 0), Decision::kTake);
    EXPECT_FALSE(rule.holding());
  }
  // A frame that is no command at all (the group refuses it with its reason) is not held either.
  can::Frame garbage;
  garbage.id = kCommandId;
  garbage.len = 1;
  garbage.data[0] = 0xEE;
  EXPECT_EQ(rule.on_frame(garbage, Origin::kBus, State::kErrorStop, true, 0), Decision::kTake);
  EXPECT_FALSE(rule.holding());
  // RESET is.
  EXPECT_EQ(rule.on_frame(command(protocol::Reset{}), Origin::kBus, State::kErrorStop, true, 0),
            Decision::kHold);
  EXPECT_TRUE(rule.holding());
}

TEST(FaultReset, HeldResetIsReleasedWhenTheStopEnds) {
  FaultReset rule;
  const can::Frame reset = command(protocol::Reset{});
  ASSERT_EQ(rule.on_frame(reset, Origin::kLocal, State::kErrorStop, true, 5 * kSecond),
            Decision::kHold);
  // Still running: nothing, however often it is asked within the bound.
  for (std::int64_t t = 5 * kSecond; t <= 15 * kSecond; t += kSecond / 4) {
    EXPECT_FALSE(rule.release(true, t).has_value()) << t;
    EXPECT_TRUE(rule.holding());
  }
  const auto r = rule.release(false, 15 * kSecond);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->stop_still_running);
  EXPECT_EQ(r->origin, Origin::kLocal);  // the reply goes where the RESET came from
  EXPECT_EQ(r->frame, reset);
  EXPECT_FALSE(rule.holding());
  EXPECT_FALSE(rule.release(false, 16 * kSecond).has_value());  // once
}

TEST(FaultReset, HeldResetIsTakenAnywayAfterTheBound) {
  // A stop that never reports its end (no ramp could be planned) holds it kMaxHoldNs at most.
  FaultReset rule;
  ASSERT_EQ(rule.on_frame(command(protocol::Reset{}), Origin::kBus, State::kErrorStop, true, 100),
            Decision::kHold);
  EXPECT_FALSE(rule.release(true, 100 + FaultReset::kMaxHoldNs).has_value());
  const auto r = rule.release(true, 100 + FaultReset::kMaxHoldNs + 1);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->stop_still_running);
  EXPECT_EQ(r->origin, Origin::kBus);
  EXPECT_FALSE(rule.holding());
}

TEST(FaultReset, AResetCountsAsDoneOnceTheLoopServedItsClear) {
  FaultReset rule;
  // Nothing posted: no count of clears ends anything (a stale count must not end the next fault).
  EXPECT_FALSE(rule.served(0));
  EXPECT_FALSE(rule.served(7));
  rule.posted(7);
  EXPECT_FALSE(rule.served(7));  // the loop has not served it yet
  EXPECT_TRUE(rule.served(8));
  EXPECT_FALSE(rule.served(8));  // once: a fault latched after it is news
  EXPECT_FALSE(rule.served(9));
  // Served late, with another clear in between (two RESETs): still done once.
  rule.posted(9);
  EXPECT_TRUE(rule.served(11));
  EXPECT_FALSE(rule.served(11));
}

TEST(FaultReset, TheReleasedResetClearsTheGroupsFault) {
  // The whole rule with the state machine: a fault while moving, RESET during its stop ramp is
  // held (the group would enable the drives into the ramp), taken once the ramp has ended.
  test::SessionMachine m(test::example_machine(), 1000, 2);
  m.send(*can::parse_cansend("680#46.01"));  // POWER on
  ASSERT_EQ(m.group().state(), State::kStandstill);
  m.run(m.group().on_fault(protocol::FaultCode::kFollowingError, 1, 0));
  ASSERT_EQ(m.group().state(), State::kErrorStop);
  FaultReset rule;
  const can::Frame reset = command(protocol::Reset{});
  ASSERT_EQ(rule.on_frame(reset, Origin::kBus, m.group().state(), true, 0), Decision::kHold);
  EXPECT_EQ(m.group().state(), State::kErrorStop);  // nothing reached the group
  EXPECT_FALSE(rule.release(true, kSecond).has_value());
  const auto r = rule.release(false, 2 * kSecond);
  ASSERT_TRUE(r.has_value());
  const Output out = m.group().on_frame(r->frame, r->origin);
  bool reset_faults = false;
  for (const auto& a : out.actions)
    reset_faults = reset_faults || a.kind == ActionKind::kResetFaults;
  EXPECT_TRUE(reset_faults);
  ASSERT_FALSE(out.frames.empty());
  const auto reply = protocol::decode_reply(out.frames.front());
  ASSERT_TRUE(reply.has_value());
  EXPECT_TRUE(std::holds_alternative<protocol::Accepted>(*reply));
  EXPECT_NE(m.group().state(), State::kErrorStop);
}

}  // namespace
}  // namespace gantry::daemon::motion
