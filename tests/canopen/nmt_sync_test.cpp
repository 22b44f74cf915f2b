// NMT frames, the SYNC producer's absolute deadlines and counter, the master heartbeat producer.
#include <gtest/gtest.h>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/heartbeat_producer.hpp"
#include "gantry/canopen/nmt.hpp"
#include "gantry/canopen/sync.hpp"

namespace gantry::canopen {
namespace {

can::Frame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  can::Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) f.data[i++] = b;
  return f;
}

TEST(Nmt, GoldenFrames) {
  EXPECT_EQ(make_nmt_command(NmtCommand::kStart, 3), frame(0x000, {0x01, 0x03}));
  EXPECT_EQ(make_nmt_command(NmtCommand::kStop, 1), frame(0x000, {0x02, 0x01}));
  EXPECT_EQ(make_nmt_command(NmtCommand::kEnterPreOperational, 2), frame(0x000, {0x80, 0x02}));
  EXPECT_EQ(make_nmt_command(NmtCommand::kResetNode, kNmtAllNodes), frame(0x000, {0x81, 0x00}));
  EXPECT_EQ(make_nmt_command(NmtCommand::kResetCommunication, 127), frame(0x000, {0x82, 0x7F}));
}

TEST(Nmt, HeartbeatStateDecoding) {
  EXPECT_EQ(nmt_state_from_heartbeat(0x00), NmtState::kBootUp);
  EXPECT_EQ(nmt_state_from_heartbeat(0x04), NmtState::kStopped);
  EXPECT_EQ(nmt_state_from_heartbeat(0x05), NmtState::kOperational);
  EXPECT_EQ(nmt_state_from_heartbeat(0x85), NmtState::kOperational);  // toggle bit masked
  EXPECT_EQ(nmt_state_from_heartbeat(0x7F), NmtState::kPreOperational);
  EXPECT_EQ(nmt_state_from_heartbeat(0x33), NmtState::kUnknown);
  EXPECT_STREQ(to_string(NmtState::kPreOperational), "pre-operational");
}

TEST(Sync, WithoutCounterIsAnEmptyFrameOn0x080) {
  SyncProducer sync({1'000'000, 0});
  can::FrameBuffer<8> out;
  sync.start(5'000);
  EXPECT_EQ(sync.poll(5'000, out), 1);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], frame(0x080, {}));
}

TEST(Sync, CounterRuns1ToNAndWraps) {
  SyncProducer sync({1'000, 3});
  can::FrameBuffer<16> out;
  sync.start(0);
  for (std::int64_t t = 0; t < 7'000; t += 1'000) sync.poll(t, out);
  ASSERT_EQ(out.size(), 7u);
  const std::uint8_t expected[] = {1, 2, 3, 1, 2, 3, 1};
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(out[i].len, 1);
    EXPECT_EQ(out[i].data[0], expected[i]) << i;
  }
}

TEST(Sync, DeadlinesStayOnTheAbsoluteGridDespiteJitter) {
  const std::int64_t period = 1'000'000;
  SyncProducer sync({period, 0});
  can::FrameBuffer<16> out;
  sync.start(100);
  // Each call comes a bit late; the next deadline must still be start + k*period, not now+period.
  sync.poll(100, out);
  EXPECT_EQ(sync.next_deadline(), 100 + period);
  sync.poll(100 + period + 300'000, out);
  EXPECT_EQ(sync.next_deadline(), 100 + 2 * period);
  sync.poll(100 + 2 * period + 999'999, out);
  EXPECT_EQ(sync.next_deadline(), 100 + 3 * period);
  EXPECT_EQ(sync.missed(), 0u);
  EXPECT_EQ(out.size(), 3u);
}

TEST(Sync, EarlyCallSendsNothing) {
  SyncProducer sync({1'000'000, 0});
  can::FrameBuffer<4> out;
  sync.start(0);
  sync.poll(0, out);
  EXPECT_EQ(sync.poll(999'999, out), 0);
  EXPECT_EQ(out.size(), 1u);
}

TEST(Sync, LateCallSkipsMissedPeriodsAndCountsThem) {
  const std::int64_t period = 1'000'000;
  SyncProducer sync({period, 0});
  can::FrameBuffer<8> out;
  sync.start(0);
  sync.poll(0, out);
  // 3.5 periods late after the deadline at 1 ms: deadlines 1, 2, 3, 4 ms have passed.
  sync.poll(4 * period + period / 2, out);
  EXPECT_EQ(out.size(), 2u);  // one SYNC, not a burst
  EXPECT_EQ(sync.last_missed(), 3u);
  EXPECT_EQ(sync.missed(), 3u);
  EXPECT_EQ(sync.next_deadline(), 5 * period);
}

TEST(Sync, CounterCountsSentSyncsAcrossSkips) {
  SyncProducer sync({1'000, 5});
  can::FrameBuffer<8> out;
  sync.start(0);
  sync.poll(0, out);
  sync.poll(10'500, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].data[0], 2);
}

TEST(HeartbeatProducer, FramesOnTheMasterIdWithOperationalState) {
  HeartbeatProducer hb({0x7F, 100'000'000, NmtState::kOperational});
  can::FrameBuffer<8> out;
  hb.start(0);
  hb.poll(0, out);
  hb.poll(50'000'000, out);  // not due
  hb.poll(100'000'000, out);
  hb.poll(350'000'000, out);  // late: one frame, next on the grid at 400 ms
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0], frame(0x77F, {0x05}));
  EXPECT_EQ(hb.next_deadline(), 400'000'000);
}

}  // namespace
}  // namespace gantry::canopen
