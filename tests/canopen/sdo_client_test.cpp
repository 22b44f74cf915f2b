// SDO client: golden vectors of CANOPEN.md, sizes, segmented upload, aborts, timeouts, queueing.
#include "gantry/canopen/sdo_client.hpp"

#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "gantry/can/frame_sink.hpp"
#include "gantry/canopen/sdo_abort.hpp"

namespace gantry::canopen {
namespace {

can::Frame bytes(std::uint32_t id, std::initializer_list<std::uint8_t> b) {
  can::Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(b.size());
  std::size_t i = 0;
  for (auto x : b) f.data[i++] = x;
  return f;
}

struct SdoFixture : ::testing::Test {
  SdoClient sdo{SdoClientConfig{500'000'000, 2, 64}};
  can::FrameBuffer<64> out;
  std::vector<SdoResult> results;
  std::int64_t now = 0;

  SdoClient::Callback collect() {
    return [this](const SdoResult& r) { results.push_back(r); };
  }
  void answer(const can::Frame& f) { EXPECT_TRUE(sdo.on_frame(f, now, out)); }
};

TEST_F(SdoFixture, GoldenDownloadOf0x1017) {
  ASSERT_TRUE(sdo.download(0x10, 0x1017, 0, 4000, 2, collect()));
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], bytes(0x610, {0x2B, 0x17, 0x10, 0x00, 0xA0, 0x0F, 0x00, 0x00}));
  answer(bytes(0x590, {0x60, 0x17, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00}));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(results[0].ok()) << results[0].message;
  EXPECT_FALSE(sdo.busy(0x10));
}

TEST_F(SdoFixture, GoldenUploadOf0x1018Sub1) {
  sdo.upload(0x10, 0x1018, 1, collect());
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], bytes(0x610, {0x40, 0x18, 0x10, 0x01, 0x00, 0x00, 0x00, 0x00}));
  answer(bytes(0x590, {0x43, 0x18, 0x10, 0x01, 0x04, 0x00, 0x00, 0x00}));
  ASSERT_EQ(results.size(), 1u);
  ASSERT_TRUE(results[0].ok());
  EXPECT_EQ(results[0].as_u32(), 4u);
  EXPECT_EQ(results[0].data.size(), 4u);
}

TEST_F(SdoFixture, DownloadCommandBytePerSize) {
  sdo.download(1, 0x6060, 0, 8, 1, nullptr);
  sdo.download(2, 0x2000, 0, 0x030201, 3, nullptr);
  sdo.download(3, 0x1016, 1, 0x007F012C, 4, nullptr);
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0], bytes(0x601, {0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0}));
  EXPECT_EQ(out[1], bytes(0x602, {0x27, 0x00, 0x20, 0x00, 0x01, 0x02, 0x03, 0}));
  EXPECT_EQ(out[2], bytes(0x603, {0x23, 0x16, 0x10, 0x01, 0x2C, 0x01, 0x7F, 0x00}));
  EXPECT_FALSE(sdo.download(1, 0x6060, 0, 8, 5, nullptr));  // no 5-byte expedited
  EXPECT_FALSE(sdo.download(0, 0x6060, 0, 8, 1, nullptr));  // node 0 is not a server
}

TEST_F(SdoFixture, ExpeditedUploadSizesAndSignExtension) {
  sdo.upload(1, 0x6061, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x581, {0x4F, 0x61, 0x60, 0x00, 0xFD, 0xEE, 0xEE, 0xEE}));  // I8 -3, junk after
  sdo.upload(1, 0x6041, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x581, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x12, 0xEE, 0xEE}));
  sdo.upload(1, 0x1000, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x581, {0x42, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));  // size not indicated
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].data.size(), 1u);
  EXPECT_EQ(results[0].as_i32(), -3);
  EXPECT_EQ(results[1].as_u32(), 0x1237u);
  EXPECT_EQ(results[2].data.size(), 4u);
  EXPECT_EQ(results[2].as_u32(), 0x00020192u);
}

TEST_F(SdoFixture, SegmentedUploadOfAString) {
  sdo.upload(5, 0x1008, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x585, {0x41, 0x08, 0x10, 0x00, 10, 0, 0, 0}));  // 10 bytes follow
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1], bytes(0x605, {0x60, 0, 0, 0, 0, 0, 0, 0}));
  answer(bytes(0x585, {0x00, 'S', 'e', 'r', 'v', 'o', ' ', 'X'}));  // toggle 0, 7 bytes, more
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2], bytes(0x605, {0x70, 0, 0, 0, 0, 0, 0, 0}));
  // toggle 1, 4 unused bytes (n = 4), last.
  answer(bytes(0x585, {0x10 | (4 << 1) | 1, '1', '0', '0', 0, 0, 0, 0}));
  ASSERT_EQ(results.size(), 1u);
  ASSERT_TRUE(results[0].ok()) << results[0].message;
  EXPECT_EQ(results[0].as_string(), "Servo X100");
}

TEST_F(SdoFixture, SegmentedUploadWithoutAnnouncedSize) {
  sdo.upload(5, 0x1008, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x585, {0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}));  // segmented, size not indicated
  ASSERT_EQ(out.size(), 2u);
  answer(bytes(0x585, {static_cast<std::uint8_t>((4 << 1) | 1), 'a', 'b', 'c', 0, 0, 0, 0}));
  ASSERT_EQ(results.size(), 1u);
  ASSERT_TRUE(results[0].ok()) << results[0].message;
  EXPECT_EQ(results[0].as_string(), "abc");
}

TEST_F(SdoFixture, SegmentWithWrongToggleAbortsTheTransfer) {
  sdo.upload(5, 0x1008, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x585, {0x41, 0x08, 0x10, 0x00, 20, 0, 0, 0}));
  answer(bytes(0x585, {0x10, 'a', 'b', 'c', 'd', 'e', 'f', 'g'}));  // toggle 1, expected 0
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].status, SdoStatus::kProtocolError);
  EXPECT_EQ(results[0].abort_code, sdo_abort::kToggleBit);
  const can::Frame& abort = out[out.size() - 1];
  EXPECT_EQ(abort, bytes(0x605, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
}

TEST_F(SdoFixture, SegmentsThatDoNotMatchTheAnnouncedSizeFail) {
  sdo.upload(5, 0x1008, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x585, {0x41, 0x08, 0x10, 0x00, 9, 0, 0, 0}));
  answer(bytes(0x585, {static_cast<std::uint8_t>((5 << 1) | 1), 'a', 'b', 0, 0, 0, 0, 0}));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].status, SdoStatus::kProtocolError);
  EXPECT_EQ(results[0].abort_code, sdo_abort::kLengthMismatch);
}

TEST_F(SdoFixture, UploadLongerThanTheLimitIsRefused) {
  sdo.upload(5, 0x1008, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x585, {0x41, 0x08, 0x10, 0x00, 200, 0, 0, 0}));  // limit is 64
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].abort_code, sdo_abort::kOutOfMemory);
}

TEST_F(SdoFixture, UnexpectedAnswerIsAProtocolError) {
  sdo.download(1, 0x1017, 0, 100, 2, collect());
  sdo.poll(now, out);
  answer(bytes(0x581, {0x43, 0x17, 0x10, 0x00, 0, 0, 0, 0}));  // an upload reply to a download
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].status, SdoStatus::kProtocolError);
  EXPECT_EQ(results[0].abort_code, sdo_abort::kCommandUnknown);
}

TEST_F(SdoFixture, AnswerForAnotherObjectIsIgnored) {
  sdo.download(1, 0x1017, 0, 100, 2, collect());
  sdo.poll(now, out);
  answer(bytes(0x581, {0x60, 0x16, 0x10, 0x01, 0, 0, 0, 0}));
  EXPECT_TRUE(results.empty());
  EXPECT_TRUE(sdo.busy(1));
  answer(bytes(0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(results[0].ok());
}

TEST_F(SdoFixture, FramesForIdleNodesAreNotConsumed) {
  EXPECT_FALSE(sdo.on_frame(bytes(0x581, {0x60, 0x17, 0x10, 0, 0, 0, 0, 0}), now, out));
  EXPECT_FALSE(sdo.on_frame(bytes(0x181, {1, 2, 3, 4, 5, 6}), now, out));
}

class SdoAbortPath : public SdoFixture, public ::testing::WithParamInterface<std::uint32_t> {};

TEST_P(SdoAbortPath, AbortIsReportedWithCodeTextAndObject) {
  const std::uint32_t code = GetParam();
  sdo.download(7, 0x1A00, 2, 0x60640020, 4, collect());
  sdo.poll(now, out);
  can::Frame a = bytes(0x587, {0x80, 0x00, 0x1A, 0x02, 0, 0, 0, 0});
  can::put_u32(&a.data[4], code);
  answer(a);
  ASSERT_EQ(results.size(), 1u);
  const SdoResult& r = results[0];
  EXPECT_EQ(r.status, SdoStatus::kAborted);
  EXPECT_EQ(r.abort_code, code);
  EXPECT_STRNE(sdo_abort_text(code), "unknown SDO abort code");
  EXPECT_NE(r.message.find(sdo_abort_text(code)), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("node 7"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("0x1A00:02"), std::string::npos) << r.message;
  EXPECT_FALSE(sdo.busy(7));
}

INSTANTIATE_TEST_SUITE_P(CanopenMdCodes, SdoAbortPath,
                         ::testing::Values(0x05040000u, 0x05040001u, 0x06010000u, 0x06010002u,
                                           0x06020000u, 0x06040041u, 0x06040042u, 0x06070010u,
                                           0x06090011u, 0x06090030u, 0x08000000u, 0x08000022u,
                                           0x05030000u, 0x06010001u, 0x08000020u));

TEST(SdoAbortText, UnknownCode) {
  EXPECT_STREQ(sdo_abort_text(0x12345678), "unknown SDO abort code");
  EXPECT_STREQ(sdo_abort_text(0x06020000), "object does not exist in the object dictionary");
}

TEST_F(SdoFixture, UploadAbortedIsReportedToo) {
  sdo.upload(3, 0x6061, 0, collect());
  sdo.poll(now, out);
  answer(bytes(0x583, {0x80, 0x61, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06}));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].abort_code, 0x06020000u);
  EXPECT_TRUE(results[0].upload);
  EXPECT_NE(results[0].message.find("read"), std::string::npos);
}

TEST_F(SdoFixture, TimeoutRetriesThenSucceeds) {
  sdo.download(4, 0x1017, 0, 100, 2, collect());
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 1u);
  now = 499'999'999;
  sdo.poll(now, out);
  EXPECT_EQ(out.size(), 1u);  // not yet
  now = 500'000'000;
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1], out[0]);  // the same request again
  answer(bytes(0x584, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_TRUE(results[0].ok());
  EXPECT_EQ(results[0].attempts, 2);
  EXPECT_EQ(sdo.timeouts(), 1u);
}

TEST_F(SdoFixture, TimeoutAfterAllRetriesReportsNodeAndObject) {
  sdo.upload(4, 0x1000, 0, collect());
  for (int i = 0; i <= 3; ++i) {
    sdo.poll(now, out);
    now += 500'000'000;
  }
  ASSERT_EQ(results.size(), 1u);
  const SdoResult& r = results[0];
  EXPECT_EQ(r.status, SdoStatus::kTimeout);
  EXPECT_EQ(r.attempts, 3);  // first + 2 retries
  EXPECT_NE(r.message.find("node 4"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("0x1000:00"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("no answer"), std::string::npos) << r.message;
  // Three requests and the abort telling the server to forget the transfer.
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[3], bytes(0x604, {0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
}

TEST_F(SdoFixture, OneTransferInFlightPerNode) {
  sdo.download(1, 0x1017, 0, 100, 2, collect());
  sdo.download(1, 0x1016, 1, 0x7F012C, 4, collect());
  sdo.download(2, 0x1017, 0, 100, 2, collect());
  sdo.poll(now, out);
  ASSERT_EQ(out.size(), 2u);  // node 1 first request, node 2 request; node 1 second waits
  EXPECT_EQ(out[0].id, 0x601u);
  EXPECT_EQ(can::get_u16(&out[0].data[1]), 0x1017);
  EXPECT_EQ(out[1].id, 0x602u);
  EXPECT_EQ(sdo.pending(1), 2u);
  sdo.poll(now, out);
  EXPECT_EQ(out.size(), 2u);  // still waiting for node 1
  answer(bytes(0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
  ASSERT_EQ(out.size(), 3u);  // the answer released the next request at once
  EXPECT_EQ(out[2].id, 0x601u);
  EXPECT_EQ(can::get_u16(&out[2].data[1]), 0x1016);
}

TEST_F(SdoFixture, CallbackMayQueueTheNextRequest) {
  sdo.upload(1, 0x1000, 0, [this](const SdoResult&) { sdo.upload(1, 0x1018, 1, collect()); });
  sdo.poll(now, out);
  answer(bytes(0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1], bytes(0x601, {0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0}));
}

TEST_F(SdoFixture, CancelReportsEveryQueuedRequest) {
  sdo.download(1, 0x1017, 0, 100, 2, collect());
  sdo.download(1, 0x1016, 1, 1, 4, collect());
  sdo.poll(now, out);
  sdo.cancel(1, now, &out);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].status, SdoStatus::kCancelled);
  EXPECT_EQ(results[1].status, SdoStatus::kCancelled);
  EXPECT_EQ(out[out.size() - 1].data[0], 0x80);  // abort for the one in flight
  EXPECT_EQ(sdo.pending(1), 0u);
}

}  // namespace
}  // namespace gantry::canopen
