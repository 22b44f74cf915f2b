// Heartbeat consumer (boot timeout, loss, recovery, reboot detection) and EMCY decoding.
#include <gtest/gtest.h>

#include <string>

#include "gantry/canopen/emcy.hpp"
#include "gantry/canopen/heartbeat_consumer.hpp"

namespace gantry::canopen {
namespace {

constexpr std::int64_t kMs = 1'000'000;

can::Frame hb(std::uint8_t node, std::uint8_t state) {
  can::Frame f;
  f.id = 0x700u + node;
  f.len = 1;
  f.data[0] = state;
  return f;
}

struct HeartbeatFixture : ::testing::Test {
  HeartbeatConsumer hc{{3, 300 * kMs, 2000 * kMs}};
  EventQueue<16> events;
  std::optional<Event> next() { return events.pop(); }
};

TEST_F(HeartbeatFixture, BootTimeoutWhenNoHeartbeatArrives) {
  hc.start(0);
  hc.poll(1999 * kMs, events);
  EXPECT_TRUE(events.empty());
  hc.poll(2000 * kMs, events);
  auto e = next();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, EventKind::kHeartbeatBootTimeout);
  EXPECT_EQ(e->node, 3);
  EXPECT_EQ(hc.status(), HeartbeatStatus::kBootTimedOut);
  hc.poll(5000 * kMs, events);
  EXPECT_TRUE(events.empty());  // reported once
  // A late first heartbeat still arms the consumer.
  EXPECT_TRUE(hc.on_frame(hb(3, 0x7F), 5001 * kMs, events));
  EXPECT_EQ(hc.status(), HeartbeatStatus::kAlive);
}

TEST_F(HeartbeatFixture, LossAfterTheConsumerTimeNamesTheNode) {
  hc.start(0);
  hc.on_frame(hb(3, 0x05), 10 * kMs, events);
  hc.poll(310 * kMs, events);  // exactly the consumer time: still fine
  EXPECT_TRUE(events.empty());
  hc.poll(311 * kMs, events);
  auto e = next();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, EventKind::kHeartbeatLost);
  EXPECT_EQ(e->node, 3);
  EXPECT_EQ(e->code, 301u);
  EXPECT_EQ(hc.status(), HeartbeatStatus::kLost);
  hc.on_frame(hb(3, 0x05), 400 * kMs, events);
  e = next();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, EventKind::kHeartbeatRecovered);
}

TEST_F(HeartbeatFixture, RegularHeartbeatsNeverTrip) {
  hc.start(0);
  for (std::int64_t t = 0; t < 5000 * kMs; t += 100 * kMs) {
    hc.on_frame(hb(3, 0x05), t, events);
    hc.poll(t + 50 * kMs, events);
  }
  EXPECT_TRUE(events.empty());
  EXPECT_EQ(hc.state(), NmtState::kOperational);
}

TEST_F(HeartbeatFixture, BootUpAfterOperationalIsAReboot) {
  hc.start(0);
  hc.on_frame(hb(3, 0x00), 1 * kMs, events);  // first boot-up: expected
  hc.on_frame(hb(3, 0x7F), 2 * kMs, events);
  hc.on_frame(hb(3, 0x05), 3 * kMs, events);
  while (auto e = next()) EXPECT_NE(e->kind, EventKind::kNodeRebooted);
  hc.on_frame(hb(3, 0x00), 4 * kMs, events);
  bool rebooted = false;
  while (auto e = next()) rebooted |= e->kind == EventKind::kNodeRebooted && e->node == 3;
  EXPECT_TRUE(rebooted);
}

TEST_F(HeartbeatFixture, ExpectedBootUpIsNotAReboot) {
  hc.start(0);
  hc.on_frame(hb(3, 0x05), 1 * kMs, events);
  hc.expect_boot_up();
  hc.on_frame(hb(3, 0x00), 2 * kMs, events);
  while (auto e = next()) EXPECT_NE(e->kind, EventKind::kNodeRebooted);
}

TEST_F(HeartbeatFixture, StateChangesAreReported) {
  hc.start(0);
  hc.on_frame(hb(3, 0x05), 1 * kMs, events);
  EXPECT_TRUE(events.empty());  // first state is not a change
  hc.on_frame(hb(3, 0x7F), 2 * kMs, events);
  auto e = next();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, EventKind::kNmtStateChanged);
  EXPECT_EQ(e->code, 0x7Fu);
  EXPECT_EQ(e->detail, 0x05u);
  EXPECT_EQ(hc.state(), NmtState::kPreOperational);
}

TEST_F(HeartbeatFixture, OtherNodesAreIgnored) {
  hc.start(0);
  EXPECT_FALSE(hc.on_frame(hb(4, 0x05), 1 * kMs, events));
  EXPECT_EQ(hc.status(), HeartbeatStatus::kWaiting);
}

can::Frame emcy_frame(std::uint8_t node, std::uint16_t code, std::uint8_t reg) {
  can::Frame f;
  f.id = 0x080u + node;
  f.len = 8;
  can::put_u16(&f.data[0], code);
  f.data[2] = reg;
  f.data[3] = 0x11;
  f.data[4] = 0x22;
  f.data[5] = 0x33;
  f.data[6] = 0x44;
  f.data[7] = 0x55;
  return f;
}

TEST(Emcy, ParsesCodeRegisterAndManufacturerBytes) {
  auto m = parse_emcy(emcy_frame(2, 0x2310, 0x03), 77);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->node, 2);
  EXPECT_EQ(m->error_code, 0x2310);
  EXPECT_EQ(m->error_register, 0x03);
  EXPECT_EQ(m->manufacturer, (std::array<std::uint8_t, 5>{0x11, 0x22, 0x33, 0x44, 0x55}));
  EXPECT_EQ(m->time_ns, 77);
  const std::string d = describe(*m);
  EXPECT_NE(d.find("over current"), std::string::npos) << d;
  EXPECT_NE(d.find("generic, current"), std::string::npos) << d;
  EXPECT_NE(d.find("11 22 33 44 55"), std::string::npos) << d;
}

TEST(Emcy, SyncIsNotAnEmcy) {
  can::Frame sync;
  sync.id = 0x080;
  EXPECT_FALSE(parse_emcy(sync));
  can::Frame sync_counter = sync;
  sync_counter.len = 1;
  EXPECT_FALSE(parse_emcy(sync_counter));
}

TEST(Emcy, ErrorCodeTable) {
  EXPECT_STREQ(emcy_error_text(0x0000), "no error / error reset");
  EXPECT_STREQ(emcy_error_text(0x1000), "generic error");
  EXPECT_STREQ(emcy_error_text(0x2310), "continuous over current");
  EXPECT_STREQ(emcy_error_text(0x3210), "DC link over voltage");
  EXPECT_STREQ(emcy_error_text(0x4310), "excess drive temperature");
  EXPECT_STREQ(emcy_error_text(0x5530), "EEPROM / flash");
  EXPECT_STREQ(emcy_error_text(0x7305), "incremental sensor 1 (encoder) fault");
  EXPECT_STREQ(emcy_error_text(0x8611), "following error");
  EXPECT_STREQ(emcy_error_text(0x8130), "life guard error or heartbeat error");
  EXPECT_STREQ(emcy_error_text(0x8120), "CAN in error passive mode");
  EXPECT_STREQ(emcy_error_text(0x8140), "recovered from bus-off");
  EXPECT_STREQ(emcy_error_text(0xFF00), "manufacturer specific (device specific)");
  EXPECT_STREQ(emcy_error_text(0xFF42), "manufacturer specific (device specific)");
  EXPECT_STREQ(emcy_error_text(0x4399), "temperature (unlisted code)");  // family fallback
}

TEST(Emcy, ErrorRegisterBits) {
  EXPECT_EQ(error_register_text(0x00), "none");
  EXPECT_EQ(error_register_text(0x89), "generic, temperature, manufacturer specific");
}

TEST(Emcy, ConsumerRaisesEventsAndClearsOnZero) {
  EmcyConsumer c(2);
  EventQueue<8> events;
  EXPECT_FALSE(c.on_frame(emcy_frame(3, 0x2310, 1), 0, events));
  EXPECT_TRUE(c.on_frame(emcy_frame(2, 0x8611, 0x21), 5, events));
  EXPECT_TRUE(c.active());
  auto e = events.pop();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, EventKind::kEmcy);
  EXPECT_EQ(e->node, 2);
  EXPECT_EQ(e->code, 0x8611u);
  EXPECT_EQ(e->detail, 0x21u);
  c.on_frame(emcy_frame(2, 0x0000, 0), 6, events);
  EXPECT_FALSE(c.active());
  EXPECT_EQ(events.pop()->kind, EventKind::kEmcyCleared);
  EXPECT_EQ(c.count(), 2u);
}

TEST(EventQueue, DropsNewestWhenFullAndCounts) {
  EventQueue<2> q;
  q.push({EventKind::kEmcy, 1, 0, 0, 0});
  q.push({EventKind::kEmcy, 2, 0, 0, 0});
  q.push({EventKind::kEmcy, 3, 0, 0, 0});
  EXPECT_EQ(q.dropped(), 1u);
  EXPECT_EQ(q.pop()->node, 1);
  EXPECT_EQ(q.pop()->node, 2);
  EXPECT_FALSE(q.pop());
}

}  // namespace
}  // namespace gantry::canopen
