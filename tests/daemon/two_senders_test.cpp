// Two senders using one job id: the second one's BEGIN starts the open job over; what the first
// sends after that cannot be the restarted sender's (a sender that begins again starts with the
// first frame of its job, and CAN keeps one sender's frames in order), so it is refused with
// two_senders and the job is dropped instead of merging both senders' frames until COMMIT.

#include <gtest/gtest.h>

#include "gantry/protocol/job_assembler.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::protocol {
namespace {

Job job_through(double x) {
  Job j;
  j.request.method = Method::k5455;
  j.request.via_points.resize(4, 3);
  j.request.via_points << 0, 0, 0, x, 20, 5, 120, 60, 10, 200, 100, 0;
  return j;
}

// Every frame of the job, COMMIT last; with `limit` a LIMIT frame after BEGIN.
std::vector<can::Frame> frames_of(const Job& job, std::uint8_t id, bool limit = false) {
  Job j = job;
  if (limit) {
    j.has_limits = true;
    j.request.limits = Limits::symmetric(3, 225, 2400, 2400);
    j.request.limits.axes[0].v_max = 100;
    j.request.limits.axes[0].v_min = -100;
  }
  EncodeOptions o;
  o.job_id = id;
  auto f = encode_job(j, o);
  EXPECT_TRUE(f.is_ok());
  return f.value();
}

class TwoSenders : public ::testing::Test {
 protected:
  TwoSenders() : asm_(settings()) {}
  static AssemblerSettings settings() {
    AssemblerSettings s;
    s.machine = test::example_machine();
    return s;
  }
  AssemblyStep feed(const can::Frame& f) {
    Decoded d = decode_command(f);
    EXPECT_TRUE(std::holds_alternative<Command>(d));
    return asm_.accept(std::get<Command>(d));
  }
  // Feeds frames [from, to) and expects each to be taken silently (or ACCEPTED for BEGIN).
  void feed_ok(const std::vector<can::Frame>& f, std::size_t from, std::size_t to) {
    for (std::size_t i = from; i < to; ++i) {
      const AssemblyStep s = feed(f[i]);
      EXPECT_TRUE(!s.reply || std::holds_alternative<Accepted>(*s.reply)) << i;
    }
  }
  static std::optional<Rejection> rejection(const AssemblyStep& s) {
    if (s.reply && std::holds_alternative<Rejection>(*s.reply))
      return std::get<Rejection>(*s.reply);
    return std::nullopt;
  }
  JobAssembler asm_;
};

TEST_F(TwoSenders, APointThatContinuesTheCutOffSequenceIsRefusedAndTheJobDropped) {
  const auto a = frames_of(job_through(50), 7);  // BEGIN, 12 POINT, COMMIT
  const auto b = frames_of(job_through(60), 7);
  feed_ok(a, 0, 7);  // A: BEGIN and points 0 and 1 (x, y, z)
  feed_ok(b, 0, 1);  // B: BEGIN of the same id starts the job over
  // A goes on with point 2 x: the restarted job expects point 0 x.
  const auto r = rejection(feed(a[7]));
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, (Rejection{7, 0x10, ProtocolError::kTwoSenders, kWholeFrame, 2}));
  EXPECT_FALSE(asm_.open());
  // B's frames now find no job: both senders have been told, neither job runs half merged.
  const auto next = rejection(feed(b[1]));
  ASSERT_TRUE(next);
  EXPECT_EQ(next->code, ProtocolError::kNoJobOpen);
}

TEST_F(TwoSenders, TheCommitOfTheCutOffSequenceIsRefused) {
  const auto a = frames_of(job_through(50), 7);
  const auto b = frames_of(job_through(60), 7);
  feed_ok(a, 0, a.size() - 1);  // A: every frame but COMMIT
  feed_ok(b, 0, 4);             // B: BEGIN, point 0, point 1 x
  const auto r = rejection(feed(a.back()));
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, (Rejection{7, 0x40, ProtocolError::kTwoSenders, kWholeFrame, 0}));
  EXPECT_FALSE(asm_.open());
}

TEST_F(TwoSenders, AValueThatContradictsTheRestartedJobIsRefused) {
  // A was still sending its limits when B began again: no point to continue, but A's point 0 x
  // comes first, and B's own point 0 x then contradicts it.
  const auto a = frames_of(job_through(50), 7, true);  // BEGIN, 9 LIMIT, 12 POINT, COMMIT
  const auto b = frames_of(job_through(60), 7);
  const std::size_t p0 = 10;  // A's point 0 x
  ASSERT_EQ(a[p0].data[0], 0x10);
  feed_ok(a, 0, p0);
  feed_ok(b, 0, 1);
  feed_ok(a, p0, p0 + 1);  // A's point 0 x: the restarted job expects exactly that frame
  auto c = job_through(60);
  c.request.via_points(0, 0) = 1.0;  // B's point 0 x differs from A's
  const auto b2 = frames_of(c, 7);
  const auto r = rejection(feed(b2[1]));
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, (Rejection{7, 0x10, ProtocolError::kTwoSenders, kWholeFrame, 0}));
  EXPECT_FALSE(asm_.open());
}

TEST_F(TwoSenders, OneSenderThatBeginsAgainIsNotTakenForTwo) {
  const auto a = frames_of(job_through(50), 7);
  feed_ok(a, 0, 5);  // BEGIN, point 0, point 1 x
  feed_ok(a, 0, 1);  // it lost track and begins again ...
  feed_ok(a, 1, a.size() - 1);
  const AssemblyStep done = feed(a.back());  // ... and commits the whole job
  EXPECT_FALSE(done.reply);
  ASSERT_TRUE(done.job);
  EXPECT_DOUBLE_EQ(done.job->request.via_points(1, 0), 50.0);
}

TEST_F(TwoSenders, AFrameDeliveredTwiceIsOnlyADuplicate) {
  // CAN may deliver one frame twice (an error in the last bit of its end of frame makes the
  // sender repeat it): the same value again is no proof of a second sender.
  const auto a = frames_of(job_through(50), 7);
  feed_ok(a, 0, 3);
  feed_ok(a, 0, 1);
  feed_ok(a, 1, 3);
  const auto r = rejection(feed(a[2]));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->code, ProtocolError::kDuplicate);
  EXPECT_TRUE(asm_.open());
  // Without a restart, a different value is a correction refused as a duplicate, as before.
  const auto b = frames_of(job_through(60), 8);
  asm_.abort();
  feed_ok(b, 0, 5);
  auto c = job_through(61);
  const auto other = frames_of(c, 8);
  const auto d = rejection(feed(other[4]));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->code, ProtocolError::kDuplicate);
}

}  // namespace
}  // namespace gantry::daemon::protocol
