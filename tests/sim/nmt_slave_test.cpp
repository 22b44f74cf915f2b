// sim::NmtSlave alone: NMT transitions, the boot-up frame, heartbeat production and the watch on
// the master, against a dictionary holding only 0x1016 and 0x1017.

#include "gantry/sim/nmt_slave.hpp"

#include <gtest/gtest.h>

#include "gantry/canopen/cia301.hpp"
#include "gantry/canopen/cob_id.hpp"

namespace gantry::sim {
namespace {

namespace od = canopen::od;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::uint8_t kNode = 9;

class NmtSlaveTest : public ::testing::Test {
 protected:
  NmtSlaveTest() {
    dict.add(od::kConsumerHeartbeatTime, 1, DataType::kU32, Access::kReadWrite, 0, 0, 0x00FFFFFF);
    dict.add(od::kProducerHeartbeatTime, 0, DataType::kU16, Access::kReadWrite, 0, 0, 0xFFFF);
  }
  static can::Frame command(NmtCommand c, std::uint8_t node) {
    return canopen::make_nmt_command(c, node);
  }
  ObjectDictionary dict;
  NmtSlave slave{kNode, dict};
  can::FrameVector out;
};

TEST_F(NmtSlaveTest, BootSendsBootUpAndEntersPreOperational) {
  EXPECT_EQ(slave.state(), NmtState::kBootUp);
  slave.boot(0, out);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].id, canopen::kCobHeartbeat + kNode);
  EXPECT_EQ(out.frames[0].len, 1);
  EXPECT_EQ(out.frames[0].data[0], 0x00);
  EXPECT_EQ(slave.state(), NmtState::kPreOperational);
}

TEST_F(NmtSlaveTest, CommandsChangeTheStateAndResetsAreHandedBack) {
  slave.boot(0, out);
  EXPECT_EQ(slave.on_command(command(NmtCommand::kStart, kNode)), NmtCommand::kStart);
  EXPECT_EQ(slave.state(), NmtState::kOperational);
  // Start while operational changes nothing, so nothing is reported.
  EXPECT_EQ(slave.on_command(command(NmtCommand::kStart, kNode)), std::nullopt);
  EXPECT_EQ(slave.on_command(command(NmtCommand::kStop, 0)), NmtCommand::kStop);
  EXPECT_EQ(slave.state(), NmtState::kStopped);
  EXPECT_EQ(slave.on_command(command(NmtCommand::kEnterPreOperational, kNode)),
            NmtCommand::kEnterPreOperational);
  EXPECT_EQ(slave.state(), NmtState::kPreOperational);
  // The resets are the device's: the state stays until it boots again.
  EXPECT_EQ(slave.on_command(command(NmtCommand::kResetNode, kNode)), NmtCommand::kResetNode);
  EXPECT_EQ(slave.on_command(command(NmtCommand::kResetCommunication, 0)),
            NmtCommand::kResetCommunication);
  EXPECT_EQ(slave.state(), NmtState::kPreOperational);
}

TEST_F(NmtSlaveTest, IgnoresOtherNodesShortFramesAndUnknownCommands) {
  slave.boot(0, out);
  EXPECT_EQ(slave.on_command(command(NmtCommand::kStart, kNode + 1)), std::nullopt);
  can::Frame short_frame = command(NmtCommand::kStart, kNode);
  short_frame.len = 1;
  EXPECT_EQ(slave.on_command(short_frame), std::nullopt);
  can::Frame unknown = command(NmtCommand::kStart, kNode);
  unknown.data[0] = 0x03;
  EXPECT_EQ(slave.on_command(unknown), std::nullopt);
  EXPECT_EQ(slave.state(), NmtState::kPreOperational);
}

TEST_F(NmtSlaveTest, ProducesOnAbsoluteDeadlinesAndSkipsAfterAStall) {
  dict.set(od::kProducerHeartbeatTime, 0, 100);
  slave.boot(0, out);
  out.frames.clear();
  EXPECT_EQ(slave.next_deadline_ns(true, kMs), 100 * kMs);
  slave.produce(99 * kMs, true, out);
  EXPECT_TRUE(out.frames.empty());
  slave.produce(101 * kMs, true, out);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].data[0], static_cast<std::uint8_t>(NmtState::kPreOperational));
  EXPECT_EQ(slave.next_deadline_ns(true, kMs), 200 * kMs);  // not 201: absolute deadlines
  // A stall of several periods: one frame, then the period counts from the stall's end.
  slave.produce(750 * kMs, true, out);
  EXPECT_EQ(out.frames.size(), 2u);
  EXPECT_EQ(slave.next_deadline_ns(true, kMs), 850 * kMs);
  // Not sending keeps the schedule and takes the producer out of the deadlines.
  slave.produce(850 * kMs, false, out);
  EXPECT_EQ(out.frames.size(), 2u);
  EXPECT_EQ(slave.next_deadline_ns(false, kMs), std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(slave.next_deadline_ns(true, kMs), 950 * kMs);
}

TEST_F(NmtSlaveTest, WatchesTheMasterOnceItWasHeard) {
  dict.set(od::kConsumerHeartbeatTime, 1, (std::int64_t{1} << 16) | 50);  // node 1, 50 ms
  slave.boot(0, out);
  EXPECT_FALSE(slave.master_lost(1000 * kMs));  // never heard: not watched
  slave.on_heartbeat(2, 0);                     // another node's heartbeat does not arm it
  EXPECT_FALSE(slave.master_lost(1000 * kMs));
  slave.on_heartbeat(1, 1000 * kMs);
  EXPECT_EQ(slave.next_deadline_ns(true, kMs), 1051 * kMs);
  EXPECT_FALSE(slave.master_lost(1050 * kMs));  // exactly the time: not yet overdue
  EXPECT_TRUE(slave.master_lost(1051 * kMs));
  EXPECT_FALSE(slave.master_lost(1100 * kMs));  // once, until heard again
  slave.on_heartbeat(1, 1200 * kMs);
  slave.consumer_time_written();  // a new 0x1016 waits for the next heartbeat
  EXPECT_FALSE(slave.master_lost(2000 * kMs));
  slave.on_heartbeat(1, 2000 * kMs);
  slave.boot(2001 * kMs, out);  // a boot forgets the master too
  EXPECT_FALSE(slave.master_lost(3000 * kMs));
}

}  // namespace
}  // namespace gantry::sim
