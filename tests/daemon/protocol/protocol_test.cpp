// The job protocol: decoder ranges, reply round trips, the assembler's refusals (order,
// duplicates, interleaving senders, missing points, checksum, size, machine check) and the
// encoder's refusals of what the frames cannot carry.

#include <gtest/gtest.h>

#include "gantry/can/frame_text.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/control_message.hpp"
#include "gantry/protocol/job_assembler.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "gantry/protocol/reply.hpp"
#include "gantry/protocol/reply_text.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::protocol {
namespace {

can::Frame frame(const char* text) {
  auto f = can::parse_cansend(text);
  EXPECT_TRUE(f.has_value()) << text;
  return f.value_or(can::Frame{});
}

Rejection rejection(const char* text) {
  Decoded d = decode_command(frame(text));
  EXPECT_TRUE(std::holds_alternative<Rejection>(d)) << text;
  return std::holds_alternative<Rejection>(d) ? std::get<Rejection>(d) : Rejection{};
}

Command command(const char* text) {
  Decoded d = decode_command(frame(text));
  EXPECT_TRUE(std::holds_alternative<Command>(d)) << text;
  return std::holds_alternative<Command>(d) ? std::get<Command>(d) : Command{Reset{}};
}

TEST(Decoder, DecodesEveryCommand) {
  EXPECT_EQ(std::get<Begin>(command("680#01.07.03.01.0400.0A00")),
            (Begin{7, Method::k5455, 1, 4, 10}));
  EXPECT_EQ(std::get<Point>(command("680#11.07.0200.3CF6FFFF")), (Point{7, 1, 2, -2500}));
  EXPECT_EQ(std::get<Limit>(command("680#20.07.02.01.10270000")),
            (Limit{7, 2, Quantity::kAcceleration, 10000}));
  EXPECT_EQ(std::get<CycleJerk>(command("680#30.07.01.00.B0FFFFFF")), (CycleJerk{7, 1, -80}));
  EXPECT_EQ(std::get<Commit>(command("680#40.07.0400.EB07")), (Commit{7, 4, 0x07EB}));
  EXPECT_EQ(std::get<Start>(command("680#41.07")), Start{7});
  EXPECT_EQ(std::get<Stop>(command("680#42.00")), Stop{0});
  EXPECT_EQ(std::get<Abort>(command("680#43.09")), Abort{9});
  EXPECT_TRUE(std::holds_alternative<Reset>(command("680#44")));
  EXPECT_TRUE(std::holds_alternative<StatusRequest>(command("680#45")));
  EXPECT_EQ(std::get<Power>(command("680#46.01")), Power{true});
}

TEST(Decoder, EncodeIsTheInverse) {
  for (const char* t : {"680#0107030104000A00", "680#110702003CF6FFFF", "680#2007020110270000",
                        "680#30070100B0FFFFFF", "680#40070400EB07", "680#4107", "680#4200",
                        "680#4309", "680#44", "680#45", "680#4601", "680#4600"}) {
    EXPECT_EQ(can::to_cansend(encode_command(command(t), 0x680)), t);
  }
}

TEST(Decoder, RefusesUnknownCommandsAndWrongLengths) {
  EXPECT_EQ(rejection("680#99.07").code, ProtocolError::kUnknownCommand);
  EXPECT_EQ(rejection("680#").code, ProtocolError::kUnknownCommand);
  EXPECT_EQ(rejection("680#R").code, ProtocolError::kUnknownCommand);
  const Rejection r = rejection("680#41");
  EXPECT_EQ(r, (Rejection{0, 0x41, ProtocolError::kBadLength, kWholeFrame, 1}));
  EXPECT_EQ(rejection("680#01.07.03.00.0400.01").code, ProtocolError::kBadLength);
  EXPECT_EQ(rejection("680#10.07.0000.000000").code, ProtocolError::kBadLength);
  EXPECT_EQ(rejection("680#45.00").code, ProtocolError::kBadLength);
}

TEST(Decoder, ChecksEveryField) {
  EXPECT_EQ(rejection("680#01.00.03.00.0400.0100"),
            (Rejection{0, 1, ProtocolError::kBadJobId, 1, 0}));
  EXPECT_EQ(rejection("680#01.07.04.00.0400.0100"),
            (Rejection{7, 1, ProtocolError::kOutOfRange, 2, 4}));
  EXPECT_EQ(rejection("680#01.07.03.02.0400.0100").code, ProtocolError::kReservedNotZero);
  EXPECT_EQ(rejection("680#01.07.03.00.0000.0100").field, 4);
  EXPECT_EQ(rejection("680#01.07.03.00.0400.0000").field, 6);
  EXPECT_EQ(rejection("680#10.00.0000.00000000").code, ProtocolError::kBadJobId);
  EXPECT_EQ(rejection("680#20.07.03.00.10270000").field, 2);
  EXPECT_EQ(rejection("680#20.07.00.03.10270000").field, 3);
  EXPECT_EQ(rejection("680#20.07.00.00.00000000").code, ProtocolError::kBadLimit);
  EXPECT_EQ(rejection("680#30.07.00.01.10270000").code, ProtocolError::kReservedNotZero);
  EXPECT_EQ(rejection("680#40.00.0400.0000").code, ProtocolError::kBadJobId);
  EXPECT_EQ(rejection("680#41.00").code, ProtocolError::kBadJobId);
  EXPECT_EQ(rejection("680#46.02").code, ProtocolError::kOutOfRange);
}

TEST(Decoder, Jog) {
  // Axis 1 at -12.34 mm/s; velocity 0 ramps to rest.
  EXPECT_EQ(std::get<Jog>(command("680#50.01.00.2EFBFFFF.00")), (Jog{1, -1234}));
  EXPECT_EQ(std::get<Jog>(command("680#50.00.00.00000000.00")), (Jog{0, 0}));
  EXPECT_EQ(can::to_cansend(encode_command(Jog{2, 500}, 0x680)), "680#500200F401000000");
  EXPECT_EQ(rejection("680#50.01.00.2EFBFFFF"),
            (Rejection{0, 0x50, ProtocolError::kBadLength, kWholeFrame, 7}));
  EXPECT_EQ(rejection("680#50.03.00.64000000.00"),
            (Rejection{0, 0x50, ProtocolError::kOutOfRange, 1, 3}));
  // Every flag bit is reserved (a jog by distance is JOG_DISTANCE).
  EXPECT_EQ(rejection("680#50.01.01.64000000.00"),
            (Rejection{0, 0x50, ProtocolError::kReservedNotZero, 2, 1}));
  EXPECT_EQ(rejection("680#50.01.80.64000000.00").code, ProtocolError::kReservedNotZero);
  EXPECT_EQ(rejection("680#50.01.00.64000000.01"),
            (Rejection{0, 0x50, ProtocolError::kReservedNotZero, 7, 1}));
  // 10 m/s is the most a frame may carry; 10.00001 m/s is out of range.
  EXPECT_TRUE(std::holds_alternative<Command>(decode_command(frame("680#50.00.00.40420F00.00"))));
  EXPECT_EQ(rejection("680#50.00.00.41420F00.00").field, 3);
  EXPECT_EQ(rejection("680#50.00.00.BFBDF0FF.00").field, 3);
}

TEST(Decoder, JogDistance) {
  // Axis 2 by -25.000 mm at up to 50.0 mm/s: the velocity in 0.01 mm/s, with the distance's sign.
  EXPECT_EQ(std::get<Jog>(command("680#51.02.589EFFFF.F401")), (Jog{2, -5000, -25000}));
  EXPECT_EQ(std::get<Jog>(command("680#51.00.A8610000.0100")), (Jog{0, 10, 25000}));
  // The most either field carries: +-2147 m, 6553.5 mm/s.
  EXPECT_EQ(std::get<Jog>(command("680#51.01.FFFFFF7F.FFFF")), (Jog{1, 655350, 2147483647}));
  EXPECT_EQ(can::to_cansend(encode_command(Jog{2, -5000, -25000}, 0x680)), "680#5102589EFFFFF401");
  // Encoded: the velocity rounded to the frame's 0.1 mm/s.
  EXPECT_EQ(can::to_cansend(encode_command(Jog{0, 1234, 1000}, 0x680)), "680#5100E80300007B00");
  EXPECT_EQ(rejection("680#51.01.A8610000.F4"),
            (Rejection{0, 0x51, ProtocolError::kBadLength, kWholeFrame, 7}));
  EXPECT_EQ(rejection("680#51.03.A8610000.F401"),
            (Rejection{0, 0x51, ProtocolError::kOutOfRange, 1, 3}));
  EXPECT_EQ(rejection("680#51.01.00000000.F401"),
            (Rejection{0, 0x51, ProtocolError::kOutOfRange, 2, 1}));
  EXPECT_EQ(rejection("680#51.01.A8610000.0000"),
            (Rejection{0, 0x51, ProtocolError::kOutOfRange, 6, 1}));
}

TEST(Replies, JogDone) {
  const Done d{0, Outcome::kStopped, 1500, jog_end_byte(2, JogEnd::kDeadman)};
  const auto back = decode_reply(encode_reply(d, 0x681));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(std::get<Done>(*back), d);
  const auto ended = jog_ended(d);
  ASSERT_TRUE(ended.has_value());
  EXPECT_EQ(ended->axis, 2);
  EXPECT_EQ(ended->why, JogEnd::kDeadman);
  // A HOME's DONE (axis byte 0..2 or FF) and a job's are no jog's.
  EXPECT_FALSE(jog_ended(Done{0, Outcome::kCompleted, 10, 0xFF}).has_value());
  EXPECT_FALSE(jog_ended(Done{0, Outcome::kCompleted, 10, 1}).has_value());
  EXPECT_FALSE(jog_ended(Done{4, Outcome::kCompleted, 10, 0}).has_value());
  // At the JOG_DISTANCE target (why 6), and on axis c (5) of a 6-axis machine.
  const auto reached = jog_ended(Done{0, Outcome::kCompleted, 10, 0x65});
  ASSERT_TRUE(reached.has_value());
  EXPECT_EQ(reached->axis, 5);
  EXPECT_EQ(reached->why, JogEnd::kDistanceReached);
  EXPECT_FALSE(jog_ended(Done{0, Outcome::kCompleted, 10, 0x70}).has_value());
  EXPECT_STREQ(to_string(StateCode::kJogging), "Jogging");
  EXPECT_TRUE(decode_reply(encode_reply(StatusReply{0, StateCode::kJogging}, 0x681)).has_value());
}

TEST(Replies, RoundTrip) {
  const Reply replies[] = {
      Accepted{7, 0x40, 2},
      Rejected{7, 0x12, ProtocolError::kPointOutOfOrder, 2, 3},
      PlanResult{7, ProtocolError::kOk, true, 1989},
      Progress{7, StateCode::kContinuousMotion, 42, 123456},
      StatusReply{7, StateCode::kPlanning, 3, ProtocolError::kBadChecksum, 4},
      Done{7, Outcome::kStopped, 777},
      Fault{7, FaultCode::kFollowingError, 1, 0xDEADBEEF},
  };
  for (const Reply& r : replies) {
    const can::Frame f = encode_reply(r, 0x681);
    EXPECT_EQ(f.id, 0x681u);
    auto back = decode_reply(f);
    ASSERT_TRUE(back.has_value()) << can::to_cansend(f);
    EXPECT_EQ(*back, r) << can::to_cansend(f);
  }
  EXPECT_FALSE(decode_reply(frame("681#80.07.40")).has_value());
  EXPECT_FALSE(decode_reply(frame("681#99.07.40.00")).has_value());
  EXPECT_STREQ(to_string(ProtocolError::kBadChecksum), "bad_checksum");
  EXPECT_STRNE(describe(ProtocolError::kQueueFull), "unknown error code");
}

TEST(Replies, EveryFaultCodeIsDecodedAndNamed) {
  for (int code = 1; code <= 12; ++code) {
    const Fault f{3, static_cast<FaultCode>(code), 0xFF, 7};
    const auto back = decode_reply(encode_reply(f, 0x681));
    ASSERT_TRUE(back.has_value()) << "fault " << code;
    EXPECT_EQ(std::get<Fault>(*back), f);
    EXPECT_STRNE(to_string(f.code), "unknown") << "fault " << code;
  }
  EXPECT_FALSE(decode_reply(frame("681#86.03.0D.FF.07000000")).has_value());
  EXPECT_STREQ(to_string(FaultCode::kHomingFailed), "homing_failed");
  EXPECT_STREQ(to_string(FaultCode::kSkew), "skew");
  EXPECT_STREQ(to_string(FaultCode::kStopFailed), "stop_failed");
}

TEST(Replies, ReadAsText) {
  EXPECT_EQ(to_text(Rejected{7, 0x40, ProtocolError::kBadChecksum, 4, 2027}),
            "job 7: REJECTED COMMIT: bad_checksum (checksum at COMMIT does not match the frames "
            "received; field 4, index 2027)");
  EXPECT_EQ(to_text(PlanResult{7, ProtocolError::kOk, false, 1989}),
            "job 7: PLANNED, total time 1.989 s");
  EXPECT_EQ(to_text(Progress{7, StateCode::kDiscreteMotion, 25, 500}),
            "job 7: DiscreteMotion 25 % after 0.500 s");
  EXPECT_EQ(to_text(Done{7, Outcome::kCompleted, 1990}), "job 7: DONE completed after 1.990 s");
  EXPECT_EQ(to_text(Fault{7, FaultCode::kDriveFault, 2, 0x8611}),
            "job 7: FAULT drive_fault (axis 2, detail 0x00008611)");
  // Skew: detail = first node << 24 | second node << 16 | um; bytes 4..7 of the frame LE.
  EXPECT_EQ(to_text(Fault{7, FaultCode::kSkew, 0, 0x010401F6}),
            "job 7: FAULT skew (axis 0, nodes 1 and 4, 0.502 mm apart)");
  const auto skew = decode_reply(frame("681#86.07.0C.00.F6010401"));
  ASSERT_TRUE(skew.has_value());
  EXPECT_EQ(std::get<Fault>(*skew), (Fault{7, FaultCode::kSkew, 0, 0x010401F6}));
  EXPECT_EQ(command_name(0x11), "POINT_Y");
  EXPECT_EQ(command_name(0x99), "0x99");
}

// A test fixture feeding frames straight into an assembler.
class Assembly : public ::testing::Test {
 protected:
  Assembly() : asm_(settings()) {}
  static AssemblerSettings settings() {
    AssemblerSettings s;
    s.machine = test::example_machine();
    s.machine.caps.max_points = 6;
    return s;
  }
  AssemblyStep feed(const can::Frame& f) {
    Decoded d = decode_command(f);
    EXPECT_TRUE(std::holds_alternative<Command>(d)) << can::to_cansend(f);
    const Command& c = std::get<Command>(d);
    AssemblyStep s = asm_.accept(c);
    if (!s.reply || !std::holds_alternative<Rejection>(*s.reply)) sent_.push_back(f);
    return s;
  }
  AssemblyStep feed(const char* t) { return feed(frame(t)); }
  static Rejection rejected(const AssemblyStep& s) {
    EXPECT_TRUE(s.reply && std::holds_alternative<Rejection>(*s.reply));
    return s.reply && std::holds_alternative<Rejection>(*s.reply) ? std::get<Rejection>(*s.reply)
                                                                  : Rejection{};
  }
  void point(int job, int index, int x, int y, int z) {
    const int v[] = {x, y, z};
    for (int a = 0; a < 3; ++a) {
      EXPECT_FALSE(
          feed(encode_command(Point{static_cast<std::uint8_t>(job), static_cast<std::uint8_t>(a),
                                    static_cast<std::uint16_t>(index), v[a]},
                              0x680))
              .reply);
    }
  }
  can::Frame commit(int job, int points) {
    std::vector<can::Frame> mine;
    for (const auto& f : sent_) {
      if (f.data[1] == job) mine.push_back(f);
    }
    return encode_command(Commit{static_cast<std::uint8_t>(job), static_cast<std::uint16_t>(points),
                                 job_checksum(mine)},
                          0x680);
  }
  JobAssembler asm_;
  std::vector<can::Frame> sent_;  // the frames accepted, for the checksum
};

TEST_F(Assembly, AssemblesAJobWithLimitsAndCycleJerk) {
  auto s = feed("680#01.05.01.01.0200.0300");  // 445, start when planned, 2 points, 3 cycles
  ASSERT_TRUE(s.reply);
  EXPECT_EQ(std::get<Accepted>(*s.reply), (Accepted{5, 1, 0}));
  EXPECT_FALSE(feed("680#20.05.01.00.10270000").reply);  // y velocity 100 mm/s
  EXPECT_FALSE(feed("680#20.05.02.02.A0860100").reply);  // z jerk 1000 mm/s^3
  EXPECT_FALSE(feed("680#30.05.00.00.50C30000").reply);  // x cycle jerk 500 mm/s^3
  point(5, 0, 1000, 2000, 3000);
  point(5, 1, 10000, -0, -5000);
  auto done = feed(commit(5, 2));
  EXPECT_FALSE(done.reply);
  ASSERT_TRUE(done.job);
  const BusJob& j = *done.job;
  EXPECT_EQ(j.id, 5);
  EXPECT_TRUE(j.start_when_planned);
  EXPECT_EQ(j.request.method, Method::k445);
  EXPECT_EQ(j.request.repetitions, 3);
  EXPECT_DOUBLE_EQ(j.request.via_points(0, 2), 3.0);
  EXPECT_DOUBLE_EQ(j.request.via_points(1, 2), -5.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[1].v_max, 100.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[1].v_min, -100.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[2].j_max, 1000.0);
  EXPECT_DOUBLE_EQ(j.request.limits.axes[0].v_max, 225.0);  // not given: machine limit
  ASSERT_EQ(j.request.cycle_jerk.size(), 3u);
  EXPECT_DOUBLE_EQ(j.request.cycle_jerk[0], 500.0);
  EXPECT_FALSE(asm_.open());
}

TEST_F(Assembly, RefusesOutOfOrderAndDuplicatePoints) {
  feed("680#01.07.01.00.0200.0100");
  EXPECT_EQ(rejected(feed("680#11.07.0000.00000000")),
            (Rejection{7, 0x11, ProtocolError::kPointOutOfOrder, 0, 0}));  // y before x
  EXPECT_EQ(rejected(feed("680#10.07.0100.00000000")),
            (Rejection{7, 0x10, ProtocolError::kPointOutOfOrder, 2, 0}));  // point 1 before point 0
  point(7, 0, 1, 2, 3);
  EXPECT_EQ(rejected(feed("680#12.07.0000.00000000")).code, ProtocolError::kDuplicate);
  EXPECT_EQ(rejected(feed("680#10.07.0200.00000000")).code, ProtocolError::kTooManyPoints);
  feed("680#20.07.00.00.10270000");
  EXPECT_EQ(rejected(feed("680#20.07.00.00.10270000")).code, ProtocolError::kDuplicate);
  EXPECT_EQ(rejected(feed("680#30.07.00.00.10270000")).code, ProtocolError::kNotCyclic);
  point(7, 1, 4, 5, 6);  // the refused frames changed nothing: the job goes on
  EXPECT_TRUE(feed(commit(7, 2)).job);
}

TEST_F(Assembly, RefusesASecondSendersInterleavedJob) {
  feed("680#01.07.01.00.0200.0100");
  point(7, 0, 1, 2, 3);
  EXPECT_EQ(rejected(feed("680#01.08.01.00.0200.0100")),
            (Rejection{8, 1, ProtocolError::kOtherJobOpen, 1, 7}));
  EXPECT_EQ(rejected(feed("680#10.08.0000.00000000")).code, ProtocolError::kOtherJobOpen);
  EXPECT_EQ(rejected(feed("680#40.08.0200.0000")).code, ProtocolError::kOtherJobOpen);
  point(7, 1, 4, 5, 6);
  auto s = feed(commit(7, 2));
  ASSERT_TRUE(s.job);
  EXPECT_DOUBLE_EQ(s.job->request.via_points(1, 2), 0.006);
}

TEST_F(Assembly, BeginWithTheSameIdStartsOver) {
  feed("680#01.07.01.00.0200.0100");
  point(7, 0, 1, 2, 3);
  sent_.clear();
  auto again = feed("680#01.07.01.00.0200.0100");
  ASSERT_TRUE(again.reply);
  EXPECT_TRUE(std::holds_alternative<Accepted>(*again.reply));
  point(7, 0, 9, 9, 9);
  point(7, 1, 4, 5, 6);
  auto s = feed(commit(7, 2));
  ASSERT_TRUE(s.job);
  EXPECT_DOUBLE_EQ(s.job->request.via_points(0, 0), 0.009);
}

TEST_F(Assembly, CommitChecksCountAndChecksum) {
  EXPECT_EQ(rejected(feed("680#40.07.0200.0000")).code, ProtocolError::kNoJobOpen);
  EXPECT_EQ(rejected(feed("680#10.07.0000.00000000")).code, ProtocolError::kNoJobOpen);
  feed("680#01.07.01.00.0200.0100");
  point(7, 0, 1, 2, 3);
  const can::Frame early = commit(7, 2);
  EXPECT_EQ(rejected(feed(early)), (Rejection{7, 0x40, ProtocolError::kMissingPoints, 2, 1}));
  feed("680#10.07.0100.04000000");
  EXPECT_EQ(rejected(feed(commit(7, 2))).index, 1);  // point 1 still incomplete
  feed("680#11.07.0100.05000000");
  feed("680#12.07.0100.06000000");
  const can::Frame good = commit(7, 2);
  EXPECT_EQ(
      rejected(feed(encode_command(Commit{7, 3, can::get_u16(good.data.data() + 4)}, 0x680))).code,
      ProtocolError::kMissingPoints);
  can::Frame bad = good;
  bad.data[4] ^= 1;
  const Rejection r = rejected(feed(bad));
  EXPECT_EQ(r.code, ProtocolError::kBadChecksum);
  EXPECT_EQ(r.field, 4);
  EXPECT_EQ(r.index, can::get_u16(good.data.data() + 4));  // the daemon's own sum
  EXPECT_TRUE(feed(good).job);
}

TEST_F(Assembly, RefusesOversizedAndUndersizedJobs) {
  EXPECT_EQ(rejected(feed("680#01.07.03.00.0700.0100")),
            (Rejection{7, 1, ProtocolError::kTooManyPoints, 4, 6}));
  EXPECT_EQ(rejected(feed("680#01.07.03.00.0300.0100")),
            (Rejection{7, 1, ProtocolError::kTooFewPoints, 4, 4}));
  EXPECT_FALSE(asm_.open());
}

TEST_F(Assembly, ChecksTheJobAgainstTheMachine) {
  feed("680#01.07.01.00.0200.0100");
  point(7, 0, 0, 0, 0);
  point(7, 1, 0, 300001, 0);  // y beyond the 300 mm soft limit
  EXPECT_EQ(rejected(feed(commit(7, 2))),
            (Rejection{7, 0x40, ProtocolError::kOutsideWorkspace, 1, 1}));
  asm_.abort();
  sent_.clear();
  feed("680#01.07.01.00.0200.0100");
  feed("680#20.07.02.01.A0BB0D00");  // z acceleration 9000 mm/s^2 > 2400
  point(7, 0, 0, 0, 0);
  point(7, 1, 1000, 1000, 1000);
  EXPECT_EQ(rejected(feed(commit(7, 2))),
            (Rejection{7, 0x40, ProtocolError::kAboveMachineLimit, 2, 1}));
}

TEST(MachineCheck, AsymmetricMachineLimitsAndJobFiles) {
  MachineEnvelope m = test::example_machine();
  m.limits.axes[0].v_min = -100.0;  // x slower in the negative direction
  PlanRequest r;
  r.via_points = Eigen::MatrixXd::Zero(2, 3);
  r.limits = Limits::symmetric(3, 150.0, 1000.0, 1000.0);
  auto v = check_job(r, m);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kAboveMachineLimit);
  EXPECT_EQ(v->axis, 0);
  EXPECT_EQ(v->quantity, 0);
  EXPECT_NE(v->message.find("exceeds the machine limit"), std::string::npos) << v->message;
  r.limits.axes[0].v_min = -90.0;
  EXPECT_FALSE(check_job(r, m));
  r.via_points(1, 2) = -20.5;
  v = check_job(r, m);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->code, ProtocolError::kOutsideWorkspace);
  EXPECT_EQ(v->point, 1);
  r.via_points = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_EQ(check_job(r, m)->code, ProtocolError::kWrongAxisCount);
}

// The machine's modes ([axes.<name>] modes) reach every one-cycle job the assembler completes,
// with the configured tolerance; a cyclic job, whose cycles never rest, is planned without them.
TEST(Encoder, OneCycleBusJobsGetTheMachinesModes) {
  AssemblerSettings s;
  s.machine = test::example_machine();
  s.suppress_modes = {{4.0, 0.02, {0}}, {8.0, 0.05, {2}}};
  s.residual_tolerance = 0.0025;
  for (int repetitions : {1, 3}) {
    Job job;
    job.request.method = Method::k5455;
    job.request.via_points.resize(4, 3);
    job.request.via_points << 0, 0, 0, 10, 20, 3, 100, 50, 7, 0, 0, 0;
    job.request.repetitions = repetitions;
    EncodeOptions o;
    o.job_id = 9;
    auto frames = encode_job(job, o);
    ASSERT_TRUE(frames.is_ok()) << frames.error().message;
    JobAssembler a(s);
    std::optional<BusJob> got;
    for (const auto& f : frames.value()) {
      auto step = a.accept(std::get<Command>(decode_command(f)));
      if (step.job) got = step.job;
    }
    ASSERT_TRUE(got) << repetitions;
    const PlanOptions& po = got->request.options;
    if (repetitions == 1) {
      ASSERT_EQ(po.suppress_modes.size(), 2u);
      EXPECT_EQ(po.suppress_modes[1].frequency_hz, 8.0);
      EXPECT_EQ(po.suppress_modes[1].axes, std::vector<int>{2});
      EXPECT_EQ(po.residual_tolerance, 0.0025);
    } else {
      EXPECT_TRUE(po.suppress_modes.empty());
    }
  }
}

TEST(Encoder, RoundTripsThroughTheAssembler) {
  Job job;
  job.request.method = Method::k5455;
  job.request.via_points.resize(5, 3);
  job.request.via_points << 0, 0, 0, 10.5, 20.25, -3.125, 100, 50, 7, 200, 120, 3, 250, 200, 0;
  job.request.limits = Limits::symmetric(3, 200.0, 2000.0, 2222.22);
  job.request.repetitions = 4;
  job.request.cycle_jerk = {0.0, -150.5, 0.0};
  job.has_limits = true;
  EncodeOptions o;
  o.job_id = 42;
  auto frames = encode_job(job, o);
  ASSERT_TRUE(frames.is_ok()) << frames.error().message;
  EXPECT_EQ(frames.value().size(), 1u + 9u + 1u + 15u + 1u);
  AssemblerSettings s;
  s.machine = test::example_machine();
  JobAssembler a(s);
  std::optional<BusJob> got;
  for (const auto& f : frames.value()) {
    auto step = a.accept(std::get<Command>(decode_command(f)));
    if (step.reply && std::holds_alternative<Rejection>(*step.reply)) {
      FAIL() << can::to_cansend(f)
             << " refused: " << to_string(std::get<Rejection>(*step.reply).code);
    }
    if (step.job) got = step.job;
  }
  ASSERT_TRUE(got);
  EXPECT_EQ(got->id, 42);
  EXPECT_TRUE(got->request.via_points.isApprox(job.request.via_points, 1e-12));
  EXPECT_DOUBLE_EQ(got->request.limits.axes[2].j_max, 2222.22);
  EXPECT_EQ(got->request.repetitions, 4);
  EXPECT_DOUBLE_EQ(got->request.cycle_jerk[1], -150.5);
}

TEST(Encoder, RefusesWhatTheFramesCannotCarry) {
  Job job;
  job.request.via_points = Eigen::MatrixXd::Zero(4, 3);
  EncodeOptions o;
  EXPECT_TRUE(encode_job(job, o).is_ok());
  Job j = job;
  j.request.via_points(1, 0) = 0.0005;  // half a micrometre
  EXPECT_FALSE(encode_job(j, o).is_ok());
  j = job;
  j.durations = {1, 1, 1};
  EXPECT_FALSE(encode_job(j, o).is_ok());
  j = job;
  j.request.start.velocity = {1, 0, 0};
  EXPECT_FALSE(encode_job(j, o).is_ok());
  j = job;
  j.request.options.suppress_modes = {{4.0, 0.02, {}}};
  const auto modes = encode_job(j, o);
  ASSERT_FALSE(modes.is_ok());
  EXPECT_NE(modes.error().message.find("vibration modes"), std::string::npos)
      << modes.error().message;
  j = job;
  j.has_limits = true;
  j.request.limits = Limits::symmetric(3, 100, 100, 100);
  j.request.limits.axes[1].a_min = -50;
  EXPECT_FALSE(encode_job(j, o).is_ok());
  j = job;
  j.request.via_points = Eigen::MatrixXd::Zero(4, 2);
  EXPECT_FALSE(encode_job(j, o).is_ok());
  o.job_id = 0;
  EXPECT_FALSE(encode_job(job, o).is_ok());
}

// The control socket's framing: messages split across reads come out whole; a header that cannot
// be right is a kBadInput that says why, and the stream gives nothing after it.
TEST(ControlDecoder, SplitsTheStreamAndRefusesABadHeaderForGood) {
  const ControlMessage command{ControlType::kCommand, {0x01, 0x02, 0x03}};
  std::vector<std::uint8_t> bytes = encode_control(command);
  const ControlMessage reply{ControlType::kReply, {}};
  const std::vector<std::uint8_t> second = encode_control(reply);
  bytes.insert(bytes.end(), second.begin(), second.end());
  ControlDecoder in;
  in.feed(bytes.data(), 5);
  EXPECT_FALSE(in.next().has_value());
  in.feed(bytes.data() + 5, bytes.size() - 5);
  EXPECT_EQ(in.next(), command);
  EXPECT_EQ(in.next(), reply);
  EXPECT_TRUE(in.status()) << in.status().message();

  const auto refusal = [](std::vector<std::uint8_t> header) {
    ControlDecoder d;
    d.feed(header.data(), header.size());
    EXPECT_FALSE(d.next().has_value());
    EXPECT_FALSE(d.status());
    EXPECT_EQ(d.status().code(), ErrorCode::kBadInput);
    const std::vector<std::uint8_t> good = encode_control(ControlMessage{});
    d.feed(good.data(), good.size());
    EXPECT_FALSE(d.next().has_value()) << "nothing after a bad header";
    return d.status().message();
  };
  EXPECT_EQ(refusal({2, 1, 0, 0, 0, 0, 0, 0}), "control message version 2, expected 1");
  EXPECT_EQ(refusal({1, 1, 0, 7, 0, 0, 0, 0}), "control message header: reserved bytes are not 0");
  EXPECT_EQ(refusal({1, 1, 0, 0, 0x01, 0x00, 0x10, 0x00}),
            "control message of 1048577 bytes, more than 1048576");
}

}  // namespace
}  // namespace gantry::daemon::protocol
