// The motion state machine: transitions, the bounded queue, refusals with their reasons, faults
// and reset, driven by frames as on the bus and by the runtime's events.

#include <gtest/gtest.h>

#include <random>

#include "gantry/can/frame_text.hpp"
#include "gantry/protocol/job_encoder.hpp"
#include "session_machine.hpp"

namespace gantry::daemon::motion {
namespace {

using protocol::ProtocolError;
using protocol::Reply;

can::Frame frame(const char* t) { return *can::parse_cansend(t); }

std::vector<Reply> decoded(const std::vector<can::Frame>& frames) {
  std::vector<Reply> out;
  for (const auto& f : frames) {
    auto r = protocol::decode_reply(f);
    EXPECT_TRUE(r.has_value()) << can::to_cansend(f);
    if (r) out.push_back(*r);
  }
  return out;
}

class Group : public ::testing::Test {
 protected:
  Group() : m_(test::example_machine(), 1000, 2) {}

  std::vector<Reply> send(const char* t) { return decoded(m_.send(frame(t))); }
  std::vector<Reply> submit(int id, bool autostart = false, int repetitions = 1) {
    Job job;
    job.request.via_points.resize(4, 3);
    job.request.via_points << 0, 0, 0, 10, 10, 1, 20, 30, 2, 40, 50, 0;
    job.request.repetitions = repetitions;
    protocol::EncodeOptions o;
    o.job_id = static_cast<std::uint8_t>(id);
    o.start_when_planned = autostart;
    std::vector<can::Frame> out;
    auto frames = protocol::encode_job(job, o);
    EXPECT_TRUE(frames.is_ok());
    for (const auto& f : frames.value()) {
      for (const auto& r : m_.send(f)) out.push_back(r);
    }
    return decoded(out);
  }
  void power_on() {
    send("680#46.01");
    ASSERT_EQ(m_.group().state(), State::kStandstill);
  }
  std::vector<Reply> plan_done(int id, ProtocolError e = ProtocolError::kOk) {
    PlanOutcome o;
    o.result = e;
    o.total_time_s = 2.0;
    return decoded(m_.run(m_.group().on_plan_done(static_cast<std::uint8_t>(id), o)));
  }
  static ProtocolError refused(const std::vector<Reply>& r) {
    EXPECT_EQ(r.size(), 1u);
    if (r.empty() || !std::holds_alternative<protocol::Rejected>(r[0])) return ProtocolError::kOk;
    return std::get<protocol::Rejected>(r[0]).code;
  }
  ActionKind last_action() const { return m_.actions().back().kind; }

  test::SessionMachine m_;
};

TEST_F(Group, StartsDisabledAndRefusesMotion) {
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  EXPECT_EQ(refused(send("680#41.01")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#42.00")), ProtocolError::kWrongState);
  // A job can be typed while disabled, but not committed.
  auto r = submit(3);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Rejected>(r[1]).code, ProtocolError::kWrongState);
  // The refused COMMIT kept the job: after power on the same COMMIT goes through.
  power_on();
  EXPECT_TRUE(m_.group().assembler().open());
}

TEST_F(Group, RunsAJobThroughEveryState) {
  power_on();
  auto r = submit(1);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Accepted>(r[1]), (protocol::Accepted{1, 0x40, 0}));
  EXPECT_EQ(m_.group().state(), State::kPlanning);
  EXPECT_EQ(last_action(), ActionKind::kPlan);
  EXPECT_EQ(refused(send("680#41.01")), ProtocolError::kNotPlanned);
  r = plan_done(1);
  EXPECT_EQ(std::get<protocol::PlanResult>(r[0]).total_time_ms, 2000u);
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  EXPECT_EQ(m_.group().current_job(), 1);
  EXPECT_EQ(refused(send("680#41.02")), ProtocolError::kUnknownJob);
  send("680#41.01");
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
  EXPECT_EQ(last_action(), ActionKind::kStartMotion);
  auto p = protocol::decode_reply(*m_.group().progress(500000000));
  EXPECT_EQ(std::get<protocol::Progress>(*p).percent, 25);
  EXPECT_EQ(
      std::get<protocol::Progress>(*protocol::decode_reply(*m_.group().progress(9e9))).percent,
      100);
  r = decoded(m_.run(m_.group().on_motion_done(1, 2001000000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]),
            (protocol::Done{1, protocol::Outcome::kCompleted, 2001}));
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  EXPECT_FALSE(m_.group().progress(0));
}

TEST_F(Group, QueuesBoundedlyAndPlansInOrder) {
  power_on();
  submit(1, true);
  auto r = submit(2);
  EXPECT_EQ(std::get<protocol::Accepted>(r[1]).info, 1);  // one job ahead
  r = submit(3);
  EXPECT_EQ(std::get<protocol::Accepted>(r[1]).info, 2);
  r = submit(4);
  EXPECT_EQ(std::get<protocol::Rejected>(r[1]).code, ProtocolError::kQueueFull);
  EXPECT_EQ(refused(send("680#01.02.03.00.0400.0100")), ProtocolError::kDuplicate);  // id 2 is live
  plan_done(1);  // starts by itself (flag)
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
  EXPECT_EQ(m_.group().queued(), 2);
  r = decoded(m_.run(m_.group().on_motion_done(1, 1)));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(m_.group().state(), State::kPlanning);  // job 2 planned next
  EXPECT_EQ(m_.group().current_job(), 2);
  ASSERT_TRUE(m_.planned_job());
  EXPECT_EQ(m_.planned_job()->id, 2);
  // The refused job 4 is still assembled: now the queue has room.
  r = decoded(
      m_.send(frame(can::to_cansend(encode_command(protocol::Commit{4, 4, 0}, 0x680)).c_str())));
  EXPECT_EQ(refused(r), ProtocolError::kBadChecksum);
}

// PLCopen "buffered": a job that starts when planned is planned while the one ahead moves, from
// where that one ends (kPlan with `after`), and started behind it as soon as it is planned; DONE
// of the first comes when its own last setpoint goes out, and the second is moving from then on.
TEST_F(Group, ABufferedJobIsPlannedWhileTheOneAheadMovesAndFollowsIt) {
  power_on();
  submit(1, true);
  plan_done(1);
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
  auto r = submit(2, true);
  EXPECT_EQ(std::get<protocol::Accepted>(r[1]).info, 1);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kPlan, 2, 1}));
  EXPECT_EQ(m_.group().next_job(), 2);
  EXPECT_FALSE(m_.group().next_started());
  EXPECT_EQ(m_.group().status().queued, 1);
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);  // job 1 moves on
  // START is still refused while anything moves; the buffered job needs none.
  EXPECT_EQ(refused(send("680#41.02")), ProtocolError::kWrongState);
  r = plan_done(2);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::PlanResult>(r[0]).job, 2);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kStartMotion, 2}));
  EXPECT_TRUE(m_.group().next_started());
  EXPECT_EQ(m_.group().current_job(), 1);
  // A third job waits: only one is buffered at a time.
  submit(3, true);
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kStartMotion);
  r = decoded(m_.run(m_.group().on_motion_done(1, 2000000000)));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Done>(r[0]),
            (protocol::Done{1, protocol::Outcome::kCompleted, 2000}));
  EXPECT_EQ(m_.group().current_job(), 2);
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
  // Job 3 is now buffered behind job 2, and PROGRESS is job 2's from its own start.
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kPlan, 3, 2}));
  const auto p = protocol::decode_reply(*m_.group().progress(500000000));
  ASSERT_TRUE(p);
  EXPECT_EQ(std::get<protocol::Progress>(*p).job, 2);
  EXPECT_EQ(std::get<protocol::Progress>(*p).percent, 25);  // 500 of 2000 ms
}

// Committed (or planned) too late: the job ahead ends before the buffered one is planned; the
// axes then stand still in Planning until it is, and it starts from rest as usual.
TEST_F(Group, ABufferedJobPlannedTooLateStartsFromPlanning) {
  power_on();
  submit(1, true);
  plan_done(1);
  submit(2, true);
  decoded(m_.run(m_.group().on_motion_done(1, 1)));
  EXPECT_EQ(m_.group().state(), State::kPlanning);
  EXPECT_EQ(m_.group().current_job(), 2);
  EXPECT_EQ(m_.group().next_job(), 0);
  auto r = plan_done(2);
  EXPECT_EQ(std::get<protocol::PlanResult>(r[0]).job, 2);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kStartMotion, 2}));
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
}

// A job that waits for START is not buffered; a refused buffered plan moves on to the next.
TEST_F(Group, OnlyJobsThatStartWhenPlannedAreBuffered) {
  power_on();
  submit(1, true);
  plan_done(1);
  submit(2);
  EXPECT_EQ(m_.group().next_job(), 0);
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kStartMotion);
  decoded(m_.run(m_.group().on_motion_done(1, 1)));
  EXPECT_EQ(m_.group().state(), State::kPlanning);
  plan_done(2);
  EXPECT_EQ(m_.group().state(), State::kStandstill);  // waits for START
  send("680#41.02");
  submit(3, true);
  submit(4, true);
  EXPECT_EQ(m_.group().next_job(), 3);
  auto r = plan_done(3, ProtocolError::kPlanInfeasible);
  EXPECT_EQ(std::get<protocol::PlanResult>(r[0]).result, ProtocolError::kPlanInfeasible);
  EXPECT_EQ(m_.group().next_job(), 4);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kPlan, 4, 2}));
  EXPECT_TRUE(plan_done(3).empty());  // stale
}

// STOP drops the buffered job with the queue (DONE aborted, plan discarded); ABORT of the moving
// job puts a buffered job that is still planning back in front of the queue (it is planned again
// from where the stop ends); ABORT of a started buffered job stops the motion; a fault drops it.
TEST_F(Group, StopAbortAndFaultTakeTheBufferedJobWithThem) {
  power_on();
  submit(1, true);
  plan_done(1);
  submit(2, true);
  auto r = send("680#42.00");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Done>(r[1]), (protocol::Done{2, protocol::Outcome::kAborted, 0}));
  EXPECT_EQ(m_.group().next_job(), 0);
  EXPECT_EQ(m_.group().state(), State::kStopping);
  bool discarded = false;
  for (const auto& a : m_.actions())
    discarded = discarded || a == Action{ActionKind::kDiscardPlan, 2};
  EXPECT_TRUE(discarded);
  decoded(m_.run(m_.group().on_stop_done(1)));

  submit(3, true);
  plan_done(3);
  submit(4, true);  // planning, buffered
  r = send("680#43.03");
  EXPECT_EQ(m_.group().state(), State::kStopping);
  EXPECT_EQ(m_.group().next_job(), 0);
  EXPECT_EQ(m_.group().queued(), 1);  // job 4 is back in the queue
  r = decoded(m_.run(m_.group().on_stop_done(1)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]).job, 3);
  EXPECT_EQ(m_.group().current_job(), 4);
  EXPECT_EQ(m_.group().state(), State::kPlanning);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kPlan, 4, 0}));  // from where the stop ended
  plan_done(4);

  submit(5, true);
  plan_done(5);  // started behind job 4
  ASSERT_TRUE(m_.group().next_started());
  r = send("680#43.05");
  EXPECT_EQ(m_.group().state(), State::kStopping);
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kControlledStop);
  EXPECT_EQ(std::get<protocol::Done>(r[1]), (protocol::Done{5, protocol::Outcome::kAborted, 0}));
  decoded(m_.run(m_.group().on_stop_done(1)));

  submit(6, true);
  plan_done(6);
  submit(7, true);
  r = decoded(m_.run(m_.group().on_fault(protocol::FaultCode::kDriveFault, 0, 0)));
  EXPECT_EQ(m_.group().state(), State::kErrorStop);
  EXPECT_EQ(m_.group().next_job(), 0);
  bool done7 = false;
  for (const auto& x : r) {
    if (const auto* d = std::get_if<protocol::Done>(&x)) done7 = done7 || d->job == 7;
  }
  EXPECT_TRUE(done7);
}

TEST_F(Group, PlanFailureMovesOnToTheNextJob) {
  power_on();
  submit(1);
  submit(2);
  auto r = plan_done(1, ProtocolError::kPlanInfeasible);
  EXPECT_EQ(std::get<protocol::PlanResult>(r[0]).result, ProtocolError::kPlanInfeasible);
  EXPECT_EQ(m_.group().current_job(), 2);
  EXPECT_EQ(m_.group().state(), State::kPlanning);
  EXPECT_EQ(m_.group().status().last_error, ProtocolError::kPlanInfeasible);
  EXPECT_TRUE(plan_done(1).empty());  // stale answers are ignored
}

TEST_F(Group, StopRampsDownAndDropsTheQueue) {
  power_on();
  submit(1, true, 3);
  submit(2);
  plan_done(1);
  EXPECT_EQ(m_.group().state(), State::kContinuousMotion);
  EXPECT_EQ(refused(send("680#42.05")), ProtocolError::kUnknownJob);
  auto r = send("680#42.00");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Done>(r[1]).outcome, protocol::Outcome::kAborted);  // job 2
  EXPECT_EQ(m_.group().state(), State::kStopping);
  EXPECT_EQ(last_action(), ActionKind::kControlledStop);
  EXPECT_EQ(refused({submit(3).back()}), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#46.00")), ProtocolError::kWrongState);
  r = decoded(m_.run(m_.group().on_stop_done(700000000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]), (protocol::Done{1, protocol::Outcome::kStopped, 700}));
  EXPECT_EQ(m_.group().state(), State::kStandstill);
}

TEST_F(Group, AbortDropsOneJob) {
  power_on();
  submit(1, true);
  submit(2);
  plan_done(1);
  auto r = send("680#43.02");  // queued job
  EXPECT_EQ(std::get<protocol::Done>(r[1]), (protocol::Done{2, protocol::Outcome::kAborted, 0}));
  EXPECT_EQ(m_.group().queued(), 0);
  send("680#43.01");  // the moving job: controlled stop
  EXPECT_EQ(m_.group().state(), State::kStopping);
  r = decoded(m_.run(m_.group().on_stop_done(1000000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kAborted);
  EXPECT_EQ(refused(send("680#43.09")), ProtocolError::kUnknownJob);
  send("680#01.09.03.00.0400.0100");
  EXPECT_TRUE(m_.group().assembler().open());
  send("680#43.09");  // the job being assembled
  EXPECT_FALSE(m_.group().assembler().open());
}

TEST_F(Group, FaultLeadsToErrorStopUntilReset) {
  power_on();
  submit(1, true);
  submit(2);
  plan_done(1);
  auto r = decoded(m_.run(m_.group().on_fault(protocol::FaultCode::kFollowingError, 1, 1234)));
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(std::get<protocol::Fault>(r[0]),
            (protocol::Fault{1, protocol::FaultCode::kFollowingError, 1, 1234}));
  EXPECT_EQ(std::get<protocol::Done>(r[1]).outcome, protocol::Outcome::kFaulted);
  EXPECT_EQ(std::get<protocol::Done>(r[2]).job, 2);
  EXPECT_EQ(m_.group().state(), State::kErrorStop);
  EXPECT_EQ(last_action(), ActionKind::kControlledStop);
  EXPECT_EQ(refused(send("680#01.03.03.00.0400.0100")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#41.01")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#46.01")), ProtocolError::kWrongState);
  r = send("680#45");
  EXPECT_EQ(std::get<protocol::StatusReply>(r[0]).last_fault, 1);
  send("680#44");  // reset: faults reset, drives enabled again (powered before)
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  EXPECT_EQ(m_.actions()[m_.actions().size() - 2].kind, ActionKind::kResetFaults);
  EXPECT_EQ(std::get<protocol::StatusReply>(send("680#45")[0]).last_fault, 0);
}

TEST_F(Group, WaitsForMissingDrivesAndRefusesPowerUntilTheyAreThere) {
  m_.group().set_drives_missing(0b100);  // axis z's drive is not configured
  // STATUS: WaitingForDrives, byte 3 = the axes waited for; the frame stays 8 bytes.
  auto st = std::get<protocol::StatusReply>(send("680#45")[0]);
  EXPECT_EQ(st.state, protocol::StateCode::kWaitingForDrives);
  EXPECT_EQ(st.queued, 0b100);
  EXPECT_EQ(m_.group().status_frame().len, 8);
  auto r = send("680#46.01");
  ASSERT_EQ(r.size(), 1u);
  const auto no = std::get<protocol::Rejected>(r[0]);
  EXPECT_EQ(no.code, ProtocolError::kDrivesMissing);
  EXPECT_EQ(no.index, 0b100);
  EXPECT_EQ(no.command, 0x46);
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  EXPECT_TRUE(m_.actions().empty() || last_action() != ActionKind::kEnableDrives);
  EXPECT_EQ(std::get<protocol::StatusReply>(send("680#45")[0]).last_error,
            ProtocolError::kDrivesMissing);
  send("680#46.00");  // POWER off is always taken
  EXPECT_EQ(m_.group().state(), State::kDisabled);

  m_.group().set_drives_missing(0);  // booted
  st = std::get<protocol::StatusReply>(send("680#45")[0]);
  EXPECT_EQ(st.state, protocol::StateCode::kDisabled);
  EXPECT_EQ(st.queued, 0);
  power_on();
}

TEST_F(Group, ADriveMissingInStandstillRefusesStartAndHome) {
  power_on();
  submit(1);
  plan_done(1);
  m_.group().set_drives_missing(0b001);
  EXPECT_EQ(refused(send("680#41.01")), ProtocolError::kDrivesMissing);
  m_.group().set_drives_missing(0);
  auto r = send("680#41.01");
  ASSERT_FALSE(r.empty());
  EXPECT_TRUE(std::holds_alternative<protocol::Accepted>(r[0]));
}

TEST_F(Group, HomeIsRefusedWhileADriveIsMissing) {
  power_on();
  m_.group().set_drives_missing(0b010);
  const auto no = send("680#52.FF");
  ASSERT_EQ(no.size(), 1u);
  EXPECT_EQ(std::get<protocol::Rejected>(no[0]).code, ProtocolError::kDrivesMissing);
  EXPECT_EQ(std::get<protocol::Rejected>(no[0]).index, 0b010);
  EXPECT_EQ(m_.group().state(), State::kStandstill);
}

TEST_F(Group, AResetWithADriveMissingDropsThePowerRequest) {
  power_on();
  m_.run(m_.group().on_fault(protocol::FaultCode::kHeartbeatLost, 2, 0));
  ASSERT_EQ(m_.group().state(), State::kErrorStop);
  m_.group().set_drives_missing(0b100);
  send("680#44");
  // Disabled, not enabled again: power must not come on by itself when the drive returns.
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  EXPECT_EQ(last_action(), ActionKind::kResetFaults);
  EXPECT_EQ(std::get<protocol::StatusReply>(send("680#45")[0]).state,
            protocol::StateCode::kWaitingForDrives);
  m_.group().set_drives_missing(0);
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  power_on();
}

TEST_F(Group, ResetRestartsTheDrivesFromEveryStateThatTakesIt) {
  // Lost drives (a bus-off, a reboot) whose restart did not complete at the first RESET are left
  // in Disabled or Standstill: a RESET there restarts them too, not only one in ErrorStop.
  send("680#44");
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  EXPECT_EQ(last_action(), ActionKind::kResetFaults);
  power_on();
  const std::size_t before = m_.actions().size();
  send("680#44");
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  ASSERT_EQ(m_.actions().size(), before + 1);
  EXPECT_EQ(last_action(), ActionKind::kResetFaults);
}

TEST_F(Group, PowerOffDropsEverythingWhenIdle) {
  power_on();
  submit(1);
  plan_done(1);
  auto r = send("680#46.00");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Done>(r[1]).job, 1);
  EXPECT_EQ(m_.group().state(), State::kDisabled);
  EXPECT_EQ(last_action(), ActionKind::kDisableDrives);
}

TEST_F(Group, JobsFromFilesTakeTheSameChecks) {
  power_on();
  protocol::BusJob job;
  job.id = 9;
  job.request.via_points = Eigen::MatrixXd::Zero(4, 3);
  job.request.via_points(2, 0) = 500.0;  // beyond the 400 mm soft limit
  job.request.limits = test::example_machine().limits;
  auto r = decoded(m_.run(m_.group().submit(job)));
  EXPECT_EQ(refused(r), ProtocolError::kOutsideWorkspace);
  job.request.via_points(2, 0) = 300.0;
  r = decoded(m_.run(m_.group().submit(job)));
  EXPECT_TRUE(std::holds_alternative<protocol::Accepted>(r.at(0)));
  EXPECT_EQ(m_.group().state(), State::kPlanning);
}

TEST_F(Group, IgnoresOtherIds) {
  EXPECT_TRUE(m_.send(frame("123#45")).empty());
  EXPECT_TRUE(m_.send(frame("681#45")).empty());
}

}  // namespace
}  // namespace gantry::daemon::motion

namespace gantry::daemon::motion {
namespace {

// A valid job for the fuzz below: 4..8 via points inside the example workspace, sometimes
// cyclic, sometimes starting by itself.
std::vector<can::Frame> random_job(std::mt19937& rng, std::uint8_t id) {
  Job j;
  j.request.method = Method::k5455;
  const int n = 4 + static_cast<int>(rng() % 5);
  j.request.via_points.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    j.request.via_points.row(i) << rng() % 400, rng() % 300, static_cast<int>(rng() % 140) - 20;
  }
  if (rng() % 3 == 0) {
    j.request.repetitions = 2 + static_cast<int>(rng() % 3);
    j.request.via_points.row(n - 1) = j.request.via_points.row(0);
  }
  protocol::EncodeOptions o;
  o.job_id = id;
  o.start_when_planned = rng() % 2 == 0;
  auto f = protocol::encode_job(j, o);
  EXPECT_TRUE(f.is_ok());
  return f.is_ok() ? f.value() : std::vector<can::Frame>{};
}

// Random frames (mostly with valid command bytes and lengths, random fields), whole valid jobs
// with random frames in between, and random runtime events: the state machine never throws,
// answers every command frame with well-formed replies, keeps its queue within bounds, and
// accepts enough jobs that the accepting paths were exercised, not only the refusals.
// JOG: from Standstill only, one axis at a time, refused with a reason, its end reported as
// DONE job 0 with why; jobs refused while it runs.
TEST_F(Group, JogStartsRefreshesAndEnds) {
  EXPECT_EQ(refused(send("680#50.00.00.E8030000.00")), ProtocolError::kWrongState);  // Disabled
  power_on();
  m_.group().set_positions({100.0, 100.0, 50.0});
  auto r = send("680#50.00.00.E8030000.00");  // x at 10 mm/s
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]).command, 0x50);
  EXPECT_EQ(m_.group().state(), State::kJogging);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kJogStart, 0, 0, 0, 0, 0, 1000}));
  send("680#50.00.00.E8030000.00");  // the dead-man's refresh
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kJog);
  EXPECT_EQ(m_.group().status().state, protocol::StateCode::kJogging);
  const auto p = protocol::decode_reply(*m_.group().progress(1500'000'000));
  EXPECT_EQ(std::get<protocol::Progress>(*p), (protocol::Progress{0, State::kJogging, 0, 1500}));
  // One axis at a time; jobs, START, HOME, RESET and POWER off refused while jogging.
  EXPECT_EQ(refused(send("680#50.01.00.E8030000.00")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#41.03")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#52.FF")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#44")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#46.00")), ProtocolError::kWrongState);
  r = submit(3);
  EXPECT_EQ(std::get<protocol::Rejected>(r.back()).code, ProtocolError::kWrongState);
  // The loop's dead-man stopped it: DONE job 0 stopped, why = dead-man, axis x.
  r = decoded(m_.run(m_.group().on_jog_done(protocol::JogEnd::kDeadman, 2'345'000'000)));
  ASSERT_EQ(r.size(), 1u);
  const auto done = std::get<protocol::Done>(r[0]);
  EXPECT_EQ(done.job, 0);
  EXPECT_EQ(done.outcome, protocol::Outcome::kStopped);
  EXPECT_EQ(done.elapsed_ms, 2345u);
  EXPECT_EQ(protocol::jog_ended(done)->why, protocol::JogEnd::kDeadman);
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  // A refresh that was on its way does not start it again: JOG 0 releases it first.
  r = send("680#50.00.00.E8030000.00");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Rejected>(r[0]).code, ProtocolError::kJogNotReleased);
  EXPECT_EQ(std::get<protocol::Rejected>(r[0]).index,
            static_cast<std::uint16_t>(protocol::JogEnd::kDeadman));
  send("680#50.00.00.00000000.00");
  send("680#50.00.00.E8030000.00");
  EXPECT_EQ(m_.group().state(), State::kJogging);
}

TEST_F(Group, StopAndFaultEndAJog) {
  power_on();
  m_.group().set_positions({100.0, 100.0, 50.0});
  send("680#50.02.00.18FCFFFF.00");  // z at -10 mm/s
  auto r = send("680#42.00");
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kJogStop);
  EXPECT_EQ(m_.group().state(), State::kStopping);
  EXPECT_EQ(refused(send("680#50.02.00.18FCFFFF.00")), ProtocolError::kWrongState);
  r = decoded(m_.run(m_.group().on_jog_done(protocol::JogEnd::kStop, 100'000'000)));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kStopped);
  EXPECT_EQ(protocol::jog_ended(std::get<protocol::Done>(r[0]))->axis, 2);
  EXPECT_EQ(refused(send("680#50.01.00.64000000.00")), ProtocolError::kJogNotReleased);
  // JOG 0 at rest releases it and changes nothing else; a fault while jogging: the stop ramp, DONE
  // faulted, ErrorStop.
  EXPECT_EQ(send("680#50.01.00.00000000.00").size(), 1u);
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  send("680#50.01.00.64000000.00");
  r = decoded(m_.run(m_.group().on_fault(protocol::FaultCode::kFollowingError, 1, 0)));
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kJogStop);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(std::get<protocol::Done>(r[1]).outcome, protocol::Outcome::kFaulted);
  EXPECT_EQ(protocol::jog_ended(std::get<protocol::Done>(r[1]))->why, protocol::JogEnd::kFault);
  EXPECT_EQ(m_.group().state(), State::kErrorStop);
  EXPECT_TRUE(m_.run(m_.group().on_jog_done(protocol::JogEnd::kStop, 0)).empty());
}

// JOG_DISTANCE: started with its distance, refreshed by the same frame only, let go by JOG 0,
// ended at the target (why 6, latched), refused beyond a soft limit (field 2).
TEST_F(Group, JogByDistance) {
  power_on();
  m_.group().set_positions({100.0, 100.0, 50.0});
  // x by +25 mm at up to 50 mm/s.
  auto r = send("680#51.00.A8610000.F401");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]).command, 0x51);
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kJogStart, 0, 0, 0, 0, 0, 5000, 25000}));
  send("680#51.00.A8610000.F401");  // the refresh
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kJog);
  EXPECT_EQ(refused(send("680#51.00.A8610000.F501")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#50.00.00.E8030000.00")), ProtocolError::kWrongState);
  r = decoded(m_.run(m_.group().on_jog_done(protocol::JogEnd::kDistanceReached, 793'000'000)));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kCompleted);
  EXPECT_EQ(std::get<protocol::Done>(r[0]).home_axis, 0x60);
  EXPECT_EQ(refused(send("680#51.00.A8610000.F401")), ProtocolError::kJogNotReleased);
  send("680#50.00.00.00000000.00");
  // JOG 0 mid-move: the stop ramp; DONE stopped, why 1, not latched.
  send("680#51.00.A8610000.F401");
  send("680#50.00.00.00000000.00");
  EXPECT_EQ(m_.actions().back().kind, ActionKind::kJogStop);
  EXPECT_EQ(m_.group().state(), State::kStopping);
  r = decoded(m_.run(m_.group().on_jog_done(protocol::JogEnd::kStop, 300'000'000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kStopped);
  EXPECT_EQ(protocol::jog_ended(std::get<protocol::Done>(r[0]))->why, protocol::JogEnd::kAtRest);
  // STOP that came when the move was at its target already: the DONE says it reached it.
  send("680#51.00.A8610000.F401");
  send("680#42.00");
  r = decoded(m_.run(m_.group().on_jog_done(protocol::JogEnd::kDistanceReached, 793'000'000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kCompleted);
  EXPECT_EQ(protocol::jog_ended(std::get<protocol::Done>(r[0]))->why,
            protocol::JogEnd::kDistanceReached);
  send("680#50.00.00.00000000.00");
  // x stands at 100 (max 400 in this configuration's workspace): +300.001 mm is beyond it.
  r = send("680#51.00.E1930400.F401");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Rejected>(r[0]).code, ProtocolError::kOutsideSoftLimits);
  EXPECT_EQ(std::get<protocol::Rejected>(r[0]).field, 2);
  EXPECT_EQ(m_.group().state(), State::kStandstill);
}

TEST_F(Group, JogRefusals) {
  power_on();
  // Above the machine's 225 mm/s; outside the soft limits; at one, jogging outwards.
  EXPECT_EQ(refused(send("680#50.00.00.E5570000.00")), ProtocolError::kAboveMachineLimit);
  m_.group().set_positions({-1.0, 100.0, 50.0});
  EXPECT_EQ(refused(send("680#50.00.00.64000000.00")), ProtocolError::kOutsideSoftLimits);
  m_.group().set_positions({400.0, 100.0, 50.0});
  EXPECT_EQ(refused(send("680#50.00.00.64000000.00")), ProtocolError::kOutsideSoftLimits);
  send("680#50.00.00.9CFFFFFF.00");  // inwards from the limit: fine
  EXPECT_EQ(m_.group().state(), State::kJogging);
  m_.run(m_.group().on_jog_done(protocol::JogEnd::kAtRest, 0));
  // Refused while a job is planned (waiting for START).
  submit(3);
  plan_done(3);
  EXPECT_EQ(refused(send("680#50.00.00.9CFFFFFF.00")), ProtocolError::kWrongState);
}

TEST(GroupHoming, JogOfAnAxisThatMustBeHomed) {
  auto s = test::SessionMachine::settings(test::example_machine(), 1000, 2);
  s.homing_required = 0b010;
  AxisGroup g(s);
  g.on_frame(*can::parse_cansend("680#46.01"));
  g.on_drives_enabled();
  g.set_positions({100.0, 100.0, 50.0});
  auto out = g.on_frame(*can::parse_cansend("680#50.01.00.64000000.00"));
  ASSERT_EQ(out.frames.size(), 1u);
  const auto r = std::get<protocol::Rejected>(*protocol::decode_reply(out.frames[0]));
  EXPECT_EQ(r.code, ProtocolError::kNotHomed);
  EXPECT_EQ(r.index, 0b010);
  // Axis x needs no homing.
  out = g.on_frame(*can::parse_cansend("680#50.00.00.64000000.00"));
  EXPECT_EQ(g.state(), State::kJogging);
}

TEST(GroupFuzz, RandomTrafficKeepsTheInvariants) {
  test::SessionMachine m(test::example_machine(), 8, 2);
  std::mt19937 rng(7);
  const std::uint8_t cmds[] = {0x01, 0x10, 0x11, 0x12, 0x20, 0x30, 0x40,
                               0x41, 0x42, 0x43, 0x44, 0x45, 0x46, 0x99};
  const std::uint8_t lens[] = {8, 8, 8, 8, 8, 8, 6, 2, 2, 2, 1, 1, 2, 3};
  std::vector<can::Frame> job;  // the valid job being sent, next frame first
  std::size_t next = 0;
  std::optional<std::uint8_t> pending_start;
  int commits_sent = 0, commits_accepted = 0, plans = 0, starts = 0;
  for (int i = 0; i < 20000; ++i) {
    can::Frame f;
    f.id = 0x680;
    if (next == job.size() && rng() % 40 == 0) {
      job = random_job(rng, static_cast<std::uint8_t>(1 + rng() % 6));
      next = 0;
    }
    if (next < job.size() && rng() % 8 != 0) {
      f = job[next++];
      // A job that waits for START gets one later, once it may be planned.
      if (next == job.size() && !(job[0].data[3] & protocol::kFlagStartWhenPlanned)) {
        pending_start = job[0].data[1];
      }
    } else if (pending_start && rng() % 10 == 0) {
      f = protocol::encode_command(protocol::Start{*pending_start}, 0x680);
      pending_start.reset();
    } else {
      const int k = static_cast<int>(rng() % std::size(cmds));
      f.data[0] = cmds[k];
      f.len = rng() % 10 == 0 ? static_cast<std::uint8_t>(rng() % 9) : lens[k];
      for (int b = 1; b < 8; ++b)
        f.data[b] = static_cast<std::uint8_t>(rng() % 4 == 0 ? rng() : rng() % 5);
      // Power on more often than chance would: jobs are only taken with the drives enabled.
      if (rng() % 20 == 0) f = frame("680#46.01");
    }
    std::vector<can::Frame> out = m.send(f);
    if (f.len == 6 && f.data[0] == 0x40) ++commits_sent;
    for (const auto& r : out) {
      auto d = protocol::decode_reply(r);
      const auto* a = d ? std::get_if<protocol::Accepted>(&*d) : nullptr;
      if (a && a->command == 0x40) ++commits_accepted;
      if (a && a->command == 0x41) ++starts;
    }
    // Only accepted POINT / LIMIT / CYCLE_JERK frames go unanswered.
    const bool silent_kind =
        f.len == 8 && (f.data[0] == 0x10 || f.data[0] == 0x11 || f.data[0] == 0x12 ||
                       f.data[0] == 0x20 || f.data[0] == 0x30);
    if (!silent_kind) {
      EXPECT_FALSE(out.empty()) << can::to_cansend(f);
    }
    switch (rng() % 8) {
      case 0: {
        PlanOutcome o;
        o.result = rng() % 3 == 0 ? ProtocolError::kPlanInfeasible : ProtocolError::kOk;
        o.total_time_s = (rng() % 5000) / 1000.0;
        if (m.group().state() == State::kPlanning) ++plans;
        auto more = m.run(m.group().on_plan_done(m.group().current_job(), o));
        out.insert(out.end(), more.begin(), more.end());
        break;
      }
      case 1: {
        auto more = m.run(m.group().on_motion_done(m.group().current_job(), rng() % 1000000000));
        out.insert(out.end(), more.begin(), more.end());
        break;
      }
      case 2: {
        auto more = m.run(m.group().on_stop_done(1000));
        out.insert(out.end(), more.begin(), more.end());
        break;
      }
      case 3:
        if (rng() % 50 == 0) {
          auto more = m.run(m.group().on_fault(protocol::FaultCode::kTpdoSilence, 0, 0));
          out.insert(out.end(), more.begin(), more.end());
        }
        break;
      default:
        break;
    }
    for (const auto& r : out) {
      EXPECT_EQ(r.id, 0x681u);
      EXPECT_TRUE(protocol::decode_reply(r).has_value()) << can::to_cansend(r);
    }
    EXPECT_LE(m.group().queued(), 2);
    if (m.group().state() == State::kDisabled || m.group().state() == State::kErrorStop) {
      EXPECT_EQ(m.group().current_job(), 0);
    }
  }
  // Seed 7 gives 1122 COMMITs, 174 accepted, 135 plans finished, 22 STARTs accepted: the
  // bounds (about half) leave room for changes of the generator, not for a fuzz that stopped
  // reaching the accepting paths (a state machine refusing every COMMIT would fail here).
  EXPECT_GT(commits_sent, 500);
  EXPECT_GT(commits_accepted, 80);
  EXPECT_GT(plans, 60);
  EXPECT_GT(starts, 10);
  std::printf("GroupFuzz: %d COMMITs, %d accepted, %d plans finished, %d STARTs accepted\n",
              commits_sent, commits_accepted, plans, starts);
}

}  // namespace
}  // namespace gantry::daemon::motion

namespace gantry::daemon::motion {
namespace {

// Feed override, hold and resume: the replies, the state Held, the actions for the runtime, the
// clamp to the job's headroom, and a job planned without headroom refusing HOLD.
class Feed : public Group {
 protected:
  void moving(FeedHeadroom headroom) {
    power_on();
    submit(1);
    PlanOutcome o;
    o.total_time_s = 2.0;
    m_.run(m_.group().on_plan_done(1, o, headroom));
    send("680#41.01");
    ASSERT_EQ(m_.group().state(), State::kDiscreteMotion);
  }
  std::uint8_t status_override() { return m_.group().status().override_percent; }
};

TEST_F(Feed, OverrideIsClampedToTheJobsHeadroomAndSaysThePercentInForce) {
  EXPECT_EQ(status_override(), 100);
  moving({120, 2, 3});         // 120 % at most: the jerk of z
  auto r = send("680#49.96");  // 150 %
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]), (protocol::Accepted{1, 0x49, 120}));
  EXPECT_EQ(m_.actions().back(), (Action{ActionKind::kOverride, 1, 0, 150}));
  EXPECT_EQ(status_override(), 120);
  r = send("680#49.32");  // 50 %
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]).info, 50);
  EXPECT_EQ(status_override(), 50);
  EXPECT_EQ(refused(send("680#49.97")), ProtocolError::kOutOfRange);  // 151 %
  EXPECT_EQ(refused(send("680#49")), ProtocolError::kBadLength);
  EXPECT_EQ(status_override(), 50);
  // The job ends: nothing moves, STATUS says the commanded override again.
  send("680#49.96");
  m_.run(m_.group().on_motion_done(1, 2'000'000'000));
  EXPECT_EQ(status_override(), 150);
}

TEST_F(Feed, HoldResumeAndStopWhileHeld) {
  moving({150, 0, 1});
  EXPECT_EQ(refused(send("680#48.00")), ProtocolError::kNotHeld);  // nothing held
  EXPECT_EQ(refused(send("680#47.02")), ProtocolError::kUnknownJob);
  auto r = send("680#47.00");
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]), (protocol::Accepted{1, 0x47, 0}));
  EXPECT_EQ(m_.group().state(), State::kHeld);
  EXPECT_EQ(last_action(), ActionKind::kHold);
  EXPECT_EQ(m_.group().status().state, protocol::StateCode::kHeld);
  // Held: PROGRESS goes on (real time, path percent), START is refused, COMMIT queues.
  const auto p = protocol::decode_reply(*m_.group().progress(3'000'000'000, 1'000'000'000));
  EXPECT_EQ(std::get<protocol::Progress>(*p),
            (protocol::Progress{1, protocol::StateCode::kHeld, 50, 3000}));
  EXPECT_EQ(refused(send("680#41.01")), ProtocolError::kWrongState);
  EXPECT_EQ(refused(send("680#46.00")), ProtocolError::kWrongState);  // no power off either
  // An override while held sets what RESUME ramps to; it does not move the axes.
  r = send("680#49.50");
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]).info, 80);
  EXPECT_EQ(m_.group().state(), State::kHeld);
  EXPECT_EQ(refused(send("680#48.02")), ProtocolError::kNotHeld);  // not the held job
  r = send("680#48.01");
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]), (protocol::Accepted{1, 0x48, 80}));
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
  EXPECT_EQ(last_action(), ActionKind::kResume);
  // Held again, then STOP: a controlled stop, DONE stopped.
  send("680#47.01");
  ASSERT_EQ(m_.group().state(), State::kHeld);
  r = send("680#42.00");
  EXPECT_EQ(std::get<protocol::Accepted>(r[0]).command, 0x42);
  EXPECT_EQ(m_.group().state(), State::kStopping);
  EXPECT_EQ(last_action(), ActionKind::kControlledStop);
  r = decoded(m_.run(m_.group().on_stop_done(4'000'000'000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]), (protocol::Done{1, protocol::Outcome::kStopped, 4000}));
  EXPECT_EQ(m_.group().state(), State::kStandstill);
  EXPECT_EQ(refused(send("680#47.00")), ProtocolError::kNotMoving);
}

TEST_F(Feed, AbortEndsAHeldJob) {
  moving({150, 0, 1});
  send("680#47.00");
  send("680#43.01");
  EXPECT_EQ(m_.group().state(), State::kStopping);
  const auto r = decoded(m_.run(m_.group().on_stop_done(1'000'000'000)));
  EXPECT_EQ(std::get<protocol::Done>(r[0]).outcome, protocol::Outcome::kAborted);
}

TEST_F(Feed, AJobPlannedWithoutHeadroomRunsAtFullFeedAndCanBeHeld) {
  moving({97, 1, 3});  // at 100 % its jerk on y leaves no global headroom
  // The override is taken for later jobs; this one stays at 100 %.
  EXPECT_EQ(std::get<protocol::Accepted>(send("680#49.32")[0]).info, 100);
  EXPECT_EQ(status_override(), 100);
  // HOLD is accepted all the same: the planner thread ramps where the path leaves headroom.
  const auto r = send("680#47.00");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<protocol::Accepted>(r[0]));
  EXPECT_EQ(m_.group().state(), State::kHeld);
  const auto resumed = send("680#48.00");
  ASSERT_EQ(resumed.size(), 1u);
  EXPECT_EQ(std::get<protocol::Accepted>(resumed[0]).info, 100);
  EXPECT_EQ(m_.group().state(), State::kDiscreteMotion);
}

}  // namespace
}  // namespace gantry::daemon::motion
