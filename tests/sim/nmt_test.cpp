// NMT slave, boot-up, heartbeat production.
#include <limits>

#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

TEST(Nmt, BootUpFrameOnStartThenPreOperational) {
  DriveConfig c = Bench::make_config(7);
  Drive d(c);
  can::FrameVector out;
  d.handle(make_frame(0x607, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}), 0, out);
  EXPECT_TRUE(out.frames.empty()) << "a drive that is not powered must not answer";
  d.start(1000, out);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0], make_frame(0x707, {0x00}));
  EXPECT_EQ(d.nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(d.state(), Cia402State::kSwitchOnDisabled);
}

TEST(Nmt, HeartbeatFollows0x1017OnAbsoluteDeadlines) {
  Bench b;
  b.run_ms(500);
  EXPECT_TRUE(with_id(b.take(), 0x705).size() == 1) << "only the boot-up so far (1017 = 0)";
  ASSERT_EQ(b.write(0x1017, 0, 100, 2), 0u);
  const std::int64_t t0 = b.now;
  std::vector<std::int64_t> times;
  for (int i = 0; i < 10000; ++i) {
    b.run_ns(100'000);
    for (const auto& f : with_id(b.take(), 0x705)) {
      times.push_back(b.now - t0);
      EXPECT_EQ(f.len, 1);
      EXPECT_EQ(f.data[0], 0x7F);  // pre-operational
    }
  }
  ASSERT_EQ(times.size(), 10u);
  for (std::size_t i = 0; i < times.size(); ++i) {
    EXPECT_NEAR(static_cast<double>(times[i]), (i + 1) * 100.0 * kMs, 0.1 * kMs) << i;
  }
  // Disabling stops it.
  ASSERT_EQ(b.write(0x1017, 0, 0, 2), 0u);
  b.run_ms(1000);
  EXPECT_TRUE(with_id(b.take(), 0x705).empty());
}

TEST(Nmt, StateCommandsAndTheHeartbeatStateByte) {
  Bench b;
  ASSERT_EQ(b.write(0x1017, 0, 10, 2), 0u);
  auto last_heartbeat = [&b]() {
    b.take();
    b.run_ms(10);
    const auto hb = with_id(b.take(), 0x705);
    EXPECT_EQ(hb.size(), 1u);
    return hb.empty() ? -1 : hb.back().data[0];
  };
  EXPECT_EQ(last_heartbeat(), 0x7F);
  b.nmt(0x01, b.id());
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kOperational);
  EXPECT_EQ(last_heartbeat(), 0x05);
  b.nmt(0x02, 0);  // broadcast
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kStopped);
  EXPECT_EQ(last_heartbeat(), 0x04);
  // Stopped: no SDO answers.
  b.take();
  b.receive(make_frame(0x605, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}));
  EXPECT_TRUE(with_id(b.take(), 0x585).empty());
  b.nmt(0x80, b.id());
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(last_heartbeat(), 0x7F);
  // Commands for another node are not ours.
  b.nmt(0x01, b.id() + 1);
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kPreOperational);
  // Unknown command or short frame: ignored.
  b.nmt(0x55, b.id());
  b.receive(make_frame(0x000, {0x01}));
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kPreOperational);
}

TEST(Nmt, ResetCommunicationRestoresCommunicationObjectsAndBootsAgain) {
  Bench b;
  ASSERT_EQ(b.write(0x1017, 0, 50, 2), 0u);
  ASSERT_EQ(b.write(0x6065, 0, 1234, 4), 0u);
  b.nmt(0x01, b.id());
  b.take();
  b.nmt(0x82, b.id());
  const auto frames = b.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], make_frame(0x705, {0x00}));
  EXPECT_EQ(b.drive.nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(b.read(0x1017, 0).value, 0);
  EXPECT_EQ(b.read(0x6065, 0).value, 1234) << "application objects survive reset comm";
}

TEST(Nmt, ResetNodeRestoresEverythingAndLeavesTheAxisWhereItIs) {
  DriveConfig c = bench_config();
  c.axis.mode_damping = 0.7;  // no lingering ringing in this test
  Bench b(c);
  ASSERT_EQ(b.write(0x6065, 0, 1234, 4), 0u);
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  b.rpdo1(0x0F, 2000);
  b.sync();
  b.run_ms(500);
  const std::int32_t pos = b.drive.actual_position();
  EXPECT_NEAR(pos, 2000, 2);
  b.take();
  b.nmt(0x81, 0);
  EXPECT_EQ(b.take().at(0), make_frame(0x705, {0x00}));
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(b.read(0x6065, 0).value, 10000);
  EXPECT_EQ(b.read(0x6060, 0).value, 0);
  b.run_ms(200);
  EXPECT_NEAR(b.drive.actual_position(), pos, 2);
}

TEST(Nmt, SyncIsCountedButPdosOnlyFlowInOperational) {
  Bench b;
  b.take();
  b.sync();
  b.sync();
  EXPECT_EQ(b.drive.sync_count(), 2u);
  EXPECT_TRUE(with_id(b.take(), 0x185).empty()) << "no TPDO in pre-operational";
  b.nmt(0x01, b.id());
  b.sync();
  EXPECT_EQ(with_id(b.take(), 0x185).size(), 1u);
  b.nmt(0x80, b.id());
  b.sync();
  EXPECT_TRUE(with_id(b.take(), 0x185).empty());
  b.nmt(0x02, b.id());
  b.sync();
  EXPECT_TRUE(b.take().empty());
  EXPECT_EQ(b.drive.sync_count(), 5u) << "stopped: no PDOs, but the SYNC is still counted";
}

}  // namespace
}  // namespace gantry::sim::test

namespace gantry::sim::test {
namespace {

TEST(Deadline, TellsTheProgramWhenTheTimersNeedIt) {
  Bench b;
  EXPECT_EQ(b.drive.next_deadline_ns(), std::numeric_limits<std::int64_t>::max())
      << "nothing to time in pre-operational without heartbeat";
  ASSERT_EQ(b.write(0x1017, 0, 100, 2), 0u);
  EXPECT_EQ(b.drive.next_deadline_ns(), b.now + 100 * kMs);
  ASSERT_EQ(b.write(0x1016, 1, (1u << 16) | 30, 4), 0u);
  b.receive(make_frame(0x701, {0x05}));
  EXPECT_LE(b.drive.next_deadline_ns(), b.now + 31 * kMs);
  EXPECT_GT(b.drive.next_deadline_ns(), b.now + 29 * kMs);
  b.enable_csp_by_sdo();
  EXPECT_LE(b.drive.next_deadline_ns(), b.now + kMs);
  b.drive.set_sdo_delay_ms(0);
  ASSERT_EQ(b.write(0x6040, 0, 0x02, 2), 0u);  // quick stop: watched at the model's step
  EXPECT_LE(b.drive.next_deadline_ns(), b.now + 100'000);
}

}  // namespace
}  // namespace gantry::sim::test
