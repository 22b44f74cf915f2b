// PDOs as the master maps them, and CSP timing: targets act at SYNC, TPDOs are sampled at SYNC.
#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

// The CSP mapping a master would configure in pre-operational, but on RPDO2/TPDO2 and in another
// order than the defaults, so that nothing here can pass on hard-wired packing.
void remap(Bench& b) {
  const std::uint32_t id = b.id();
  // RPDO2 at 0x300 + id: target (32) then controlword (16).
  ASSERT_EQ(b.write(0x1401, 1, 0x80000300 + id, 4), 0u);
  ASSERT_EQ(b.write(0x1401, 2, 1, 1), 0u);
  ASSERT_EQ(b.write(0x1601, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1601, 1, 0x607A0020, 4), 0u);
  ASSERT_EQ(b.write(0x1601, 2, 0x60400010, 4), 0u);
  ASSERT_EQ(b.write(0x1601, 0, 2, 1), 0u);
  ASSERT_EQ(b.write(0x1401, 1, 0x00000300 + id, 4), 0u);
  // TPDO2 at 0x280 + id: actual position (32), following error (32).
  ASSERT_EQ(b.write(0x1801, 1, 0x80000280 + id, 4), 0u);
  ASSERT_EQ(b.write(0x1801, 2, 1, 1), 0u);
  ASSERT_EQ(b.write(0x1A01, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1A01, 1, 0x60640020, 4), 0u);
  ASSERT_EQ(b.write(0x1A01, 2, 0x60F40020, 4), 0u);
  ASSERT_EQ(b.write(0x1A01, 0, 2, 1), 0u);
  ASSERT_EQ(b.write(0x1801, 1, 0x00000280 + id, 4), 0u);
  // TPDO3 at 0x380 + id: statusword (16), modes display (8).
  ASSERT_EQ(b.write(0x1802, 1, 0x80000380 + id, 4), 0u);
  ASSERT_EQ(b.write(0x1A02, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1A02, 1, 0x60410010, 4), 0u);
  ASSERT_EQ(b.write(0x1A02, 2, 0x60610008, 4), 0u);
  ASSERT_EQ(b.write(0x1A02, 0, 2, 1), 0u);
  ASSERT_EQ(b.write(0x1802, 1, 0x00000380 + id, 4), 0u);
  // The defaults go away.
  ASSERT_EQ(b.write(0x1400, 1, 0x80000200 + id, 4), 0u);
  ASSERT_EQ(b.write(0x1800, 1, 0x80000180 + id, 4), 0u);
}

can::Frame rpdo2(std::uint8_t id, std::int32_t target, std::uint16_t cw) {
  can::Frame f;
  f.id = 0x300u + id;
  f.len = 6;
  can::put_i32(&f.data[0], target);
  can::put_u16(&f.data[4], cw);
  return f;
}

TEST(Pdo, RemappedByDsoThenPackedAndUnpackedPerMapping) {
  Bench b;
  remap(b);
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  b.nmt(0x01, b.id());
  b.take();
  b.sync();
  auto frames = b.take();
  EXPECT_TRUE(with_id(frames, 0x185).empty()) << "TPDO1 was disabled";
  ASSERT_EQ(with_id(frames, 0x285).size(), 1u);
  ASSERT_EQ(with_id(frames, 0x385).size(), 1u);
  const can::Frame t3 = with_id(frames, 0x385)[0];
  EXPECT_EQ(t3.len, 3);
  EXPECT_EQ(can::get_u16(&t3.data[0]) & 0x4F, 0x40);  // switch on disabled
  EXPECT_EQ(t3.data[2], 8);                           // modes display

  // Enable through the remapped RPDO2: the controlword sits in bytes 4..5 now.
  for (std::uint16_t cw : {0x06, 0x07, 0x0F}) {
    b.receive(rpdo2(b.id(), 0, cw));
    b.sync();
  }
  b.take();
  b.sync();
  frames = b.take();
  ASSERT_EQ(with_id(frames, 0x385).size(), 1u);
  EXPECT_EQ(can::get_u16(&with_id(frames, 0x385)[0].data[0]) & 0x6F, 0x27);

  b.receive(rpdo2(b.id(), 3000, 0x0F));
  b.sync();
  EXPECT_EQ(b.drive.target_position(), 3000);
  b.run_ms(20);
  b.take();
  b.sync();
  const auto t2 = with_id(b.take(), 0x285);
  ASSERT_EQ(t2.size(), 1u);
  EXPECT_EQ(t2[0].len, 8);
  const std::int32_t actual = can::get_i32(&t2[0].data[0]);
  const std::int32_t fe = can::get_i32(&t2[0].data[4]);
  EXPECT_EQ(actual, b.drive.actual_position());
  EXPECT_GT(actual, 100) << "the axis moved towards 3000";
  EXPECT_EQ(fe, 3000 - actual);
}

TEST(Pdo, RpdoIgnoredOutsideOperationalAndOnOtherIds) {
  Bench b;
  b.rpdo1(0x06, 0);
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6040, 0), 0) << "pre-operational: PDOs are not processed";
  b.nmt(0x01, b.id());
  can::Frame other;
  other.id = 0x206;  // node 6's RPDO1
  other.len = 6;
  other.data[0] = 0x06;
  b.receive(other);
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6040, 0), 0);
  b.rpdo1(0x06, 0);
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6040, 0), 0x06);
}

TEST(Pdo, CspTargetTakesEffectAtTheSyncNotBefore) {
  Bench b;
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  b.run_ms(5);
  b.rpdo1(0x0F, 5000);
  EXPECT_EQ(b.drive.target_position(), 0) << "received, not yet in effect";
  b.run_ms(10);
  EXPECT_EQ(b.drive.axis().demand(), 0.0);
  EXPECT_EQ(b.drive.actual_position(), 0);
  b.sync();
  EXPECT_EQ(b.drive.target_position(), 5000);
  b.run_ms(2);                                     // one interpolation period (1 ms) and a bit
  EXPECT_DOUBLE_EQ(b.drive.axis().demand(), 5.0);  // mm at 1000 counts/mm
  EXPECT_GT(b.drive.axis().rigid_position(), 0.0);
  // The tool tip lags the carriage at first (the structural mode): look a little later.
  b.run_ms(30);
  EXPECT_GT(b.drive.actual_position(), 1000);
}

TEST(Pdo, TpdoSampledAtSyncBeforeThatSyncsRpdoActs) {
  Bench b;
  b.nmt(0x01, b.id());
  b.take();
  b.rpdo1(0x06, 0);
  b.sync();
  auto t1 = with_id(b.take(), 0x185);
  ASSERT_EQ(t1.size(), 1u);
  EXPECT_EQ(can::get_u16(&t1[0].data[0]) & 0x4F, 0x40) << "still switch on disabled at this SYNC";
  b.sync();
  t1 = with_id(b.take(), 0x185);
  ASSERT_EQ(t1.size(), 1u);
  EXPECT_EQ(can::get_u16(&t1[0].data[0]) & 0x6F, 0x21) << "ready to switch on one cycle later";
}

TEST(Pdo, TransmissionTypesEveryNthSyncAndAcyclic) {
  Bench b;
  ASSERT_EQ(b.write(0x1800, 2, 3, 1), 0u);  // every third SYNC
  b.nmt(0x01, b.id());
  b.take();
  int sent = 0;
  for (int i = 0; i < 9; ++i) {
    b.sync();
    sent += static_cast<int>(with_id(b.take(), 0x185).size());
  }
  EXPECT_EQ(sent, 3);
  // Type 0: at a SYNC, only when the data changed.
  ASSERT_EQ(b.write(0x1800, 2, 0, 1), 0u);
  b.sync();
  EXPECT_EQ(with_id(b.take(), 0x185).size(), 1u);
  b.sync();
  EXPECT_TRUE(with_id(b.take(), 0x185).empty());
  b.rpdo1(0x06, 0);
  b.sync();  // applies the shutdown: the sample of this SYNC is still the old state
  b.sync();
  EXPECT_EQ(with_id(b.take(), 0x185).size(), 1u);
}

TEST(Pdo, EventDrivenRpdoActsOnArrival) {
  Bench b;
  ASSERT_EQ(b.write(0x1400, 2, 255, 1), 0u);
  b.nmt(0x01, b.id());
  b.rpdo1(0x06, 0);
  EXPECT_EQ(b.drive.state(), Cia402State::kReadyToSwitchOn);
}

TEST(Pdo, ShortRpdoIsNotProcessedAndRaisesEmcy) {
  Bench b;
  b.nmt(0x01, b.id());
  b.take();
  b.receive(make_frame(0x205, {0x06, 0x00, 0x10}));  // 3 bytes for a 6-byte mapping
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6040, 0), 0);
  const auto emcy = with_id(b.take(), 0x085);
  ASSERT_EQ(emcy.size(), 1u);
  EXPECT_EQ(can::get_u16(&emcy[0].data[0]), emcy::kPdoLength);
}

TEST(Pdo, RefusedValueInRpdoIsDropped) {
  Bench b;
  // RPDO1 carries modes of operation (8 bits) only.
  ASSERT_EQ(b.write(0x1400, 1, 0x80000205, 4), 0u);
  ASSERT_EQ(b.write(0x1600, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1600, 1, 0x60600008, 4), 0u);
  ASSERT_EQ(b.write(0x1600, 0, 1, 1), 0u);
  ASSERT_EQ(b.write(0x1400, 1, 0x00000205, 4), 0u);
  b.nmt(0x01, b.id());
  b.receive(make_frame(0x205, {3}));  // profile velocity: not supported
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6061, 0), 0);
  b.receive(make_frame(0x205, {8}));
  b.sync();
  EXPECT_EQ(b.drive.dictionary().get(0x6061, 0), 8);
}

TEST(Pdo, EventDrivenTpdoOnChangeAndEventTimerWithinInhibitTime) {
  Bench b;
  // TPDO1 event-driven (255), event timer 50 ms, inhibit time 5 ms (50 x 100 us).
  ASSERT_EQ(b.write(0x1800, 1, 0x80000185, 4), 0u);
  ASSERT_EQ(b.write(0x1800, 2, 255, 1), 0u);
  ASSERT_EQ(b.write(0x1800, 3, 50, 2), 0u);
  ASSERT_EQ(b.write(0x1800, 5, 50, 2), 0u);
  ASSERT_EQ(b.write(0x1800, 1, 0x00000185, 4), 0u);
  EXPECT_EQ(b.write(0x1800, 3, 10, 2), sdo_abort::kValueRange) << "inhibit of a valid PDO";
  EXPECT_EQ(b.read(0x1800, 4).abort, sdo_abort::kSubindexDoesNotExist);
  b.nmt(0x01, b.id());
  b.take();
  // Standing still: the first one at once, then only the event timer, every 50 ms.
  std::vector<std::int64_t> times;
  for (int i = 0; i < 2000; ++i) {
    b.run_ns(100'000);
    for (std::size_t k = 0; k < with_id(b.take(), 0x185).size(); ++k) times.push_back(b.now);
  }
  ASSERT_EQ(times.size(), 4u);  // 0.1, 50.1, 100.1, 150.1 ms
  EXPECT_NEAR(static_cast<double>(times[2] - times[1]), 50.0 * kMs, 0.2 * kMs);
  // A change (shutdown -> statusword) is sent on the next check, not at a SYNC.
  ASSERT_EQ(b.write(0x6040, 0, 0x06, 2), 0u);
  b.run_ms(1.5);
  auto t1 = with_id(b.take(), 0x185);
  ASSERT_EQ(t1.size(), 1u);
  EXPECT_EQ(can::get_u16(&t1[0].data[0]) & 0x6F, 0x21);
  // Moving: the position changes all the time, but frames stay 5 ms apart (inhibit).
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  b.rpdo1(0x0F, 5000);
  b.sync();
  b.take();
  b.run_ms(100);
  const auto moving = with_id(b.take(), 0x185);
  EXPECT_GE(moving.size(), 18u);
  EXPECT_LE(moving.size(), 21u);
  EXPECT_TRUE(with_id(b.take(), 0x185).empty());
}

TEST(Pdo, SyncStartValueDelaysTheFirstTpdoUntilThatCounter) {
  Bench b;
  ASSERT_EQ(b.write(0x1019, 0, 10, 1), 0u);
  ASSERT_EQ(b.write(0x1800, 6, 4, 1), 0u);
  ASSERT_EQ(b.write(0x1800, 2, 2, 1), 0u);  // every second SYNC from counter 4 on
  b.nmt(0x01, b.id());
  b.take();
  std::vector<int> sent_at;
  for (std::uint8_t c = 1; c <= 10; ++c) {
    b.receive(make_frame(0x080, {c}));
    if (!with_id(b.take(), 0x185).empty()) sent_at.push_back(c);
  }
  EXPECT_EQ(sent_at, (std::vector<int>{5, 7, 9}));
}

}  // namespace
}  // namespace gantry::sim::test
