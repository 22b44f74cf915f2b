// The setpoint record: one sample per SYNC at which a received target took effect.
#include <fstream>
#include <sstream>

#include "gantry/sim/network.hpp"
#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

TEST(SetpointRecord, OneSamplePerReceivedTargetWithSyncCountTimeAndActual) {
  Bench b;
  b.nmt(0x01, b.id());
  b.enable_csp_by_sdo();
  b.sync();  // the target written by SDO takes effect here
  ASSERT_EQ(b.drive.record().samples().size(), 1u);
  b.drive.record().clear();
  b.sync();  // nothing received before it: nothing recorded
  EXPECT_TRUE(b.drive.record().samples().empty());
  for (int i = 1; i <= 20; ++i) {
    b.run_ms(1);
    b.rpdo1(0x0F, i * 10);
    b.sync();
  }
  b.run_ms(1);
  b.sync();  // nothing received: nothing recorded
  const auto& s = b.drive.record().samples();
  ASSERT_EQ(s.size(), 20u);
  const std::uint64_t first_sync = s[0].sync_count;
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s[i].node, b.id());
    EXPECT_EQ(s[i].target, static_cast<std::int32_t>((i + 1) * 10));
    EXPECT_EQ(s[i].sync_count, first_sync + i);
    EXPECT_EQ(s[i].time_ns, static_cast<std::int64_t>(i + 1) * kMs);
    EXPECT_TRUE(s[i].followed);
  }
  EXPECT_EQ(s[0].actual, 0);
  EXPECT_GT(s.back().actual, 0);
  EXPECT_LT(s.back().actual, 200) << "actual is the position at the SYNC, behind the target";
  EXPECT_EQ(b.drive.sync_count(), first_sync + 20);
}

TEST(SetpointRecord, TargetsWhileNotEnabledAreMarkedNotFollowed) {
  Bench b;
  b.nmt(0x01, b.id());
  b.rpdo1(0x00, 777);
  b.sync();
  ASSERT_EQ(b.drive.record().samples().size(), 1u);
  EXPECT_FALSE(b.drive.record().samples()[0].followed);
  EXPECT_EQ(b.drive.actual_position(), 0);
}

TEST(SetpointRecord, CapacityIsReservedAndOverflowCounted) {
  SetpointRecord r(3);
  EXPECT_EQ(r.capacity(), 3u);
  const SetpointSample* data = nullptr;
  for (int i = 0; i < 5; ++i) {
    r.add(SetpointSample{1, static_cast<std::uint64_t>(i), i, i, i, true});
    if (i == 0) data = r.samples().data();
  }
  EXPECT_EQ(r.samples().size(), 3u);
  EXPECT_EQ(r.overflow(), 2u);
  EXPECT_EQ(r.samples().data(), data) << "no reallocation";
}

TEST(SetpointRecord, NetworkMergesByTimeAndWritesCsv) {
  Network net({bench_config(1), bench_config(2)});
  can::FrameVector out;
  net.start(0, out);
  net.handle(make_frame(0x000, {0x01, 0x00}), 0, out);
  for (int i = 1; i <= 3; ++i) {
    for (std::uint8_t node : {2, 1}) {
      can::Frame f;
      f.id = 0x200u + node;
      f.len = 6;
      can::put_i32(&f.data[2], i * 100 + node);
      net.handle(f, i * kMs, out);
    }
    net.handle(make_frame(0x080, {}), i * kMs, out);
  }
  const auto merged = net.merged_record();
  ASSERT_EQ(merged.size(), 6u);
  EXPECT_EQ(merged[0].node, 1);
  EXPECT_EQ(merged[1].node, 2);
  EXPECT_EQ(merged[5].target, 302);
  const std::string path = ::testing::TempDir() + "/sim_record_test.csv";
  const Status written = write_csv(merged, path);
  ASSERT_TRUE(written) << written.message();
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str().substr(0, text.str().find('\n')),
            "node,sync,time_ns,target,actual,followed");
  EXPECT_NE(text.str().find("\n1,1,1000000,101,0,0\n"), std::string::npos) << text.str();
  const Status refused = write_csv(merged, "/nonexistent-dir/x.csv");
  EXPECT_EQ(refused.code(), ErrorCode::kSystem);
  EXPECT_NE(refused.message().find("/nonexistent-dir/x.csv"), std::string::npos);
}

TEST(Network, EveryDriveSeesEveryFrameAndAnswersOnlyForItself) {
  Network net({bench_config(1), bench_config(2), bench_config(3)});
  can::FrameVector out;
  net.start(0, out);
  EXPECT_EQ(out.frames.size(), 3u) << "three boot-up frames";
  out.frames.clear();
  net.handle(make_frame(0x602, {0x40, 0x00, 0x10, 0, 0, 0, 0, 0}), kMs, out);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].id, 0x582u);
  out.frames.clear();
  net.handle(make_frame(0x000, {0x01, 0x00}), 2 * kMs, out);  // all operational
  net.handle(make_frame(0x080, {}), 3 * kMs, out);
  EXPECT_EQ(with_id(out.frames, 0x181).size(), 1u);
  EXPECT_EQ(with_id(out.frames, 0x182).size(), 1u);
  EXPECT_EQ(with_id(out.frames, 0x183).size(), 1u);
  for (const auto& d : net.drives()) EXPECT_EQ(d->sync_count(), 1u);
  EXPECT_EQ(net.find(4), nullptr);
  ASSERT_NE(net.find(3), nullptr);
  EXPECT_EQ(net.find(3)->node_id(), 3);
}

}  // namespace
}  // namespace gantry::sim::test
