// Boot/configuration sequence of one drive against the scripted fake drive: the exact SDO writes in
// order, the NMT frames around them, and failures that name step, object and abort text.
#include "gantry/canopen/node_boot.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fake_drive.hpp"
#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/sdo_client.hpp"

namespace gantry::canopen {
namespace {

using testing::FakeDrive;
using testing::SdoWrite;

constexpr std::int64_t kMs = 1'000'000;

DriveSetup setup_for(std::uint8_t node) {
  DriveSetup s;
  s.node_id = node;
  s.master_node_id = 0x7F;
  s.cycle_period_us = 1000;
  s.master_heartbeat_timeout_ms = 300;
  s.producer_heartbeat_ms = 100;
  s.abort_connection_option = 3;
  s.following_error_window = 5000;
  return s;
}

struct BootFixture : ::testing::Test {
  explicit BootFixture(DriveSetup s = setup_for(2)) : setup(s), fake(s.node_id), boot(s) {}
  DriveSetup setup;
  FakeDrive fake;
  NodeBoot boot;
  SdoClient sdo{SdoClientConfig{100 * kMs, 1, 256}};
  can::FrameBuffer<64> to_drive, to_master;
  std::vector<can::Frame> sent;
  std::int64_t now = 0;

  void run(std::int64_t limit = 10'000 * kMs) {
    boot.start(now);
    while (now < limit && boot.phase() == BootPhase::kRunning) {
      boot.poll(now, sdo, to_drive);
      sdo.poll(now, to_drive);
      for (int round = 0; round < 4; ++round) {
        for (const auto& f : to_drive.frames()) {
          sent.push_back(f);
          fake.on_frame(f, to_master);
        }
        to_drive.clear();
        for (const auto& f : to_master.frames()) sdo.on_frame(f, now, to_drive);
        to_master.clear();
      }
      now += kMs;
    }
  }
};

TEST(InterpolationPeriod, UnitsAndExponentFromMicroseconds) {
  auto check = [](std::uint32_t us, int units, int exponent) {
    auto p = interpolation_period(us);
    ASSERT_TRUE(p) << us;
    EXPECT_EQ(p->units, units) << us;
    EXPECT_EQ(p->exponent, exponent) << us;
  };
  check(1000, 1, -3);
  check(2000, 2, -3);
  check(4000, 4, -3);
  check(500, 5, -4);
  check(250, 25, -5);
  check(125, 125, -6);
  check(1500, 15, -4);
  check(10000, 1, -2);
  EXPECT_FALSE(interpolation_period(1001));  // 1001 µs needs more than one byte of units
  EXPECT_FALSE(interpolation_period(0));
}

TEST_F(BootFixture, WritesTheExactSequenceInOrder) {
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kDone) << boot.failure();
  const std::vector<SdoWrite> expected = {
      {0x1400, 1, 0x80000202, 4}, {0x1400, 2, 1, 1},          {0x1600, 0, 0, 1},
      {0x1600, 1, 0x60400010, 4}, {0x1600, 2, 0x607A0020, 4}, {0x1600, 0, 2, 1},
      {0x1400, 1, 0x00000202, 4}, {0x1800, 1, 0x80000182, 4}, {0x1800, 2, 1, 1},
      {0x1A00, 0, 0, 1},          {0x1A00, 1, 0x60410010, 4}, {0x1A00, 2, 0x60640020, 4},
      {0x1A00, 0, 2, 1},          {0x1800, 1, 0x00000182, 4}, {0x1401, 1, 0x80000302, 4},
      {0x1402, 1, 0x80000402, 4}, {0x1403, 1, 0x80000502, 4}, {0x1801, 1, 0x80000282, 4},
      {0x1802, 1, 0x80000382, 4}, {0x1803, 1, 0x80000482, 4}, {0x6060, 0, 8, 1},
      {0x60C2, 1, 1, 1},          {0x60C2, 2, 0xFD, 1},       {0x1016, 1, 0x007F012C, 4},
      {0x1017, 0, 100, 2},        {0x6007, 0, 3, 2},          {0x6065, 0, 5000, 4},
  };
  EXPECT_EQ(fake.writes(), expected);
  EXPECT_EQ(boot.identity().device_type, 0x00020192u);
  EXPECT_EQ(boot.identity().vendor_id, 0xABu);
  EXPECT_EQ(boot.identity().product_code, 0x1234u);
  EXPECT_EQ(boot.identity().revision, 0x00010002u);
  EXPECT_EQ(boot.identity().serial, 0x0BADCAFEu);
  EXPECT_EQ(fake.nmt(), 0x05);  // started
}

TEST_F(BootFixture, ReadsFirstThenPreOperationalThenWritesThenStart) {
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kDone) << boot.failure();
  std::vector<std::string> order;
  for (const auto& f : sent) {
    if (f.id == 0x000) {
      order.push_back(f.data[0] == 0x80 ? "preop" : f.data[0] == 0x01 ? "start" : "nmt?");
    } else if (f.id == 0x602 && f.data[0] == 0x40) {
      char b[16];
      std::snprintf(b, sizeof b, "r%04X:%u", can::get_u16(&f.data[1]), f.data[3]);
      order.push_back(b);
    } else if (f.id == 0x602 && (f.data[0] & 0xE0) == 0x20) {
      if (order.empty() || order.back() != "w") order.push_back("w");
    }
  }
  const std::vector<std::string> expected = {"r1000:0", "r1018:1", "r1018:2", "r1018:3", "r1018:4",
                                             "preop",   "w",       "r6061:0", "w",       "start"};
  EXPECT_EQ(order, expected);
}

TEST_F(BootFixture, FailingStepNamesStepObjectAndAbortText) {
  fake.abort_write[{0x1A00, 2}] = 0x06040041;
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kFailed);
  const std::string& why = boot.failure();
  EXPECT_NE(why.find("node 2"), std::string::npos) << why;
  EXPECT_NE(why.find("TPDO1 map position actual"), std::string::npos) << why;
  EXPECT_NE(why.find("0x1A00:02"), std::string::npos) << why;
  EXPECT_NE(why.find("object cannot be mapped to the PDO"), std::string::npos) << why;
  EXPECT_EQ(boot.failure_abort_code(), 0x06040041u);
  for (const auto& f : sent) EXPECT_FALSE(f.id == 0x000 && f.data[0] == 0x01) << "started anyway";
  EXPECT_NE(boot.progress().find("failed"), std::string::npos);
}

TEST_F(BootFixture, ReadOnlyObjectAbortIsReported) {
  fake.od()[{0x6007, 0}] = {0, 2, {}, false};
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kFailed);
  EXPECT_NE(boot.failure().find("abort connection option"), std::string::npos) << boot.failure();
  EXPECT_NE(boot.failure().find("attempt to write a read only object"), std::string::npos);
}

TEST_F(BootFixture, NotACia402DeviceIsRefused) {
  fake.od()[{0x1000, 0}] = {0x00000191, 4, {}, false};  // CiA 401 I/O module
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kFailed);
  EXPECT_NE(boot.failure().find("not a CiA 402"), std::string::npos) << boot.failure();
  EXPECT_NE(boot.failure().find("device type"), std::string::npos);
  EXPECT_TRUE(fake.writes().empty());
}

TEST_F(BootFixture, ModeThatDoesNotShowUpIn0x6061Fails) {
  fake.refuse_mode = true;
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kFailed);
  EXPECT_NE(boot.failure().find("0x6061"), std::string::npos) << boot.failure();
  EXPECT_NE(boot.failure().find("reports 0 after 5 reads, expected 8"), std::string::npos)
      << boot.failure();
}

TEST_F(BootFixture, SlowDriveIsRetried) {
  fake.ignore_sdo = 1;  // the first request after power-on is lost
  run();
  EXPECT_EQ(boot.phase(), BootPhase::kDone) << boot.failure();
  EXPECT_EQ(sdo.timeouts(), 1u);
}

TEST_F(BootFixture, SilentDriveFailsWithTimeout) {
  fake.ignore_sdo = 1000;
  run();
  ASSERT_EQ(boot.phase(), BootPhase::kFailed);
  EXPECT_NE(boot.failure().find("device type"), std::string::npos) << boot.failure();
  EXPECT_NE(boot.failure().find("no answer"), std::string::npos) << boot.failure();
  EXPECT_EQ(boot.failure_abort_code(), 0x05040000u);
}

TEST_F(BootFixture, ProgressNamesTheCurrentStep) {
  EXPECT_EQ(boot.progress(), "not started");
  boot.start(0);
  EXPECT_EQ(boot.progress(),
            "step 1/" + std::to_string(boot.step_count()) + ": device type (read 0x1000:00)");
}

TEST(NodeBootPlan, FollowingErrorTimeoutOnlyWhenConfigured) {
  DriveSetup s = setup_for(1);
  const auto without = NodeBoot::plan(s).value();
  s.following_error_timeout_ms = 20;
  const auto with = NodeBoot::plan(s).value();
  ASSERT_EQ(with.size(), without.size() + 1);
  const BootStep& extra = with[with.size() - 2];
  EXPECT_EQ(extra.index, 0x6066);
  EXPECT_EQ(extra.value, 20u);
  EXPECT_EQ(with.back().kind, BootStepKind::kNmt);
  EXPECT_EQ(describe(with.back()), "NMT start");
}

TEST(NodeBootPlan, VendorWritesComeLastBeforeTheStart) {
  DriveSetup s = setup_for(1);
  const auto without = NodeBoot::plan(s).value();
  s.vendor_writes = {{0x2000, 1, 7, 1}, {0x2000, 3, 0xFFE7, 2}};
  const auto with = NodeBoot::plan(s).value();
  ASSERT_EQ(with.size(), without.size() + 2);
  for (std::size_t i = 0; i + 1 < without.size(); ++i) EXPECT_EQ(with[i].name, without[i].name);
  const BootStep& a = with[with.size() - 3];
  EXPECT_EQ(a.name, "vendor write 0x2000:01");
  EXPECT_EQ(describe(a), "write 0x2000:01 = 0x07");
  const BootStep& b = with[with.size() - 2];
  EXPECT_EQ(b.name, "vendor write 0x2000:03");
  EXPECT_EQ(describe(b), "write 0x2000:03 = 0xFFE7");
  EXPECT_EQ(with.back().kind, BootStepKind::kNmt);
}

TEST(NodeBootPlan, UnrepresentablePeriodFailsAtStart) {
  DriveSetup s = setup_for(1);
  s.cycle_period_us = 1001;
  const auto steps = NodeBoot::plan(s);
  ASSERT_FALSE(steps.is_ok());
  EXPECT_EQ(steps.error().code, ErrorCode::kBadInput);
  EXPECT_NE(steps.error().message.find("0x60C2"), std::string::npos);
  NodeBoot boot(s);
  boot.start(0);
  EXPECT_EQ(boot.phase(), BootPhase::kFailed);
}

TEST(FakeDriveSdo, DeviceNameBySegmentedUpload) {
  FakeDrive fake(9);
  SdoClient sdo;
  can::FrameBuffer<32> a, b;
  std::string name;
  sdo.upload(9, 0x1008, 0, [&](const SdoResult& r) { name = r.ok() ? r.as_string() : r.message; });
  sdo.poll(0, a);
  for (int i = 0; i < 10; ++i) {
    for (const auto& f : a.frames()) fake.on_frame(f, b);
    a.clear();
    for (const auto& f : b.frames()) sdo.on_frame(f, 0, a);
    b.clear();
  }
  EXPECT_EQ(name, "gantry fake servo drive FD-1");
}

}  // namespace
}  // namespace gantry::canopen
