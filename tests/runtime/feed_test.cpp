// Feed override, hold and resume on the whole stack, in-process (gantry_harness.hpp): the override
// changed mid-job (down, up to 150 % and clamped), HOLD at rest within the computed ramp time,
// RESUME on the same path, STOP and ABORT of a held job, HOLD of the demo job (a plan without
// global headroom). Every setpoint the loop sent keeps the machine limits on p, v, a, j and the
// differences of the positions (the harness checks it at the end of every case); here the stream is
// also checked to be the plan at the warped times, and the reaction time of a change to be the
// ring's lead.

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>

#include <cmath>
#include <cstdio>

#include "gantry/extrema.hpp"
#include "gantry/motion/feed_rate.hpp"
#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

// A job with limits below the machine's (the jerk at half of it), so that it has headroom: the
// highest override is min(150 %, 0.95 x cbrt(2)) ~ 119 % when its plan uses its own jerk limit.
proto::BusJob job_with_headroom(std::uint8_t id) {
  proto::BusJob bj;
  bj.id = id;
  bj.start_when_planned = true;
  bj.request.method = Method::k5455;
  bj.request.via_points.resize(5, 3);
  bj.request.via_points << 0, 0, 0, 60, 30, 20, 150, 90, 40, 250, 150, 30, 300, 200, 10;
  bj.request.limits = Limits::symmetric(3, 150.0, 1500.0, 1200.0);
  return bj;
}

class Feed : public ::testing::Test {
 protected:
  Feed() : g_(config_with({})) {}

  void start(std::uint8_t id = 1) {
    ASSERT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kStandstill; }, 10.0));
    g_.sys().controller().submit_job(job_with_headroom(id));
    ASSERT_TRUE(g_.run_until([&] { return g_.sys().shared().commanded.read().index > 300; }, 10.0))
        << "did not move";
    auto t = g_.sys().streamer().last_started();
    ASSERT_TRUE(t);
    plan_ = *t;
    std::vector<double> peak[3];
    for (int d = 0; d < 3; ++d) {
      for (int a = 0; a < 3; ++a) {
        const ValueRange r = trajectory_range(plan_, a, static_cast<Derivative>(d + 1));
        peak[d].push_back(std::max(std::fabs(r.min), std::fabs(r.max)));
      }
    }
    envelope_ =
        motion::feed_envelope(peak[0], peak[1], peak[2], g_.sys().config().machine().limits);
  }
  // Sends a command as from the bus; the commanded index when it was taken.
  std::uint32_t command(const proto::Command& c) {
    const std::uint32_t at = g_.sys().shared().commanded.read().index;
    g_.sys().controller().command(c);
    return at;
  }
  std::optional<proto::Accepted> accepted(std::uint8_t command_byte) {
    for (const auto& a : g_.replies_of<proto::Accepted>()) {
      if (a.command == command_byte) return a;
    }
    return std::nullopt;
  }
  std::optional<proto::Done> done(std::uint8_t job) {
    for (const auto& d : g_.replies_of<proto::Done>()) {
      if (d.job == job) return d;
    }
    return std::nullopt;
  }
  // The setpoints of job `id` taken from the ring, in order.
  std::vector<Setpoint> stream_of(std::uint32_t id) const {
    std::vector<Setpoint> out;
    for (const auto& e : g_.trace()) {
      if (e.from_ring && e.setpoint.job_id == id && !(e.setpoint.flags & kStopRamp)) {
        out.push_back(e.setpoint);
      }
    }
    return out;
  }
  // Every setpoint of the job is the plan at its (warped) job time, and job time never goes back.
  void expect_on_the_plan(const std::vector<Setpoint>& s) const {
    ASSERT_FALSE(s.empty());
    for (std::size_t i = 0; i < s.size(); ++i) {
      for (int a = 0; a < 3; ++a) {
        ASSERT_NEAR(s[i].position[a], plan_.state(a, s[i].t).p, 1e-9) << "setpoint " << i;
      }
      if (i > 0) {
        ASSERT_GE(s[i].t, s[i - 1].t) << "job time backwards at " << i;
        ASSERT_EQ(s[i].index, s[i - 1].index + 1) << "a cycle lost at " << i;
      }
    }
  }
  // The first setpoint index at or after `from` whose rate differs from `rate`.
  static std::size_t first_change(const std::vector<Setpoint>& s, std::uint32_t from, double rate) {
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s[i].index >= from && s[i].rate != rate) return i;
    }
    return s.size();
  }
  std::size_t lead() {
    return static_cast<std::size_t>(g_.sys().config().lead_ms * 1e-3 / g_.sys().period_s());
  }

  Gantry g_;
  Trajectory plan_;
  motion::FeedEnvelope envelope_;
};

// Slack on top of the ring's lead for the reaction time: the housekeeping pass that takes the
// command and the planner thread's wake-up, on a machine loaded by builds (cycles of 1 ms).
constexpr std::size_t kWakeSlack = 50;

TEST_F(Feed, OverrideDownThenUpIsClampedAndTheStreamStaysOnThePlan) {
  start();
  ASSERT_TRUE(envelope_.adjustable());
  const int max_percent = static_cast<int>(std::floor(envelope_.max_rate * 100 + 1e-9));
  ASSERT_LT(max_percent, 150) << "the job should be limited below 150 %";
  const std::uint32_t down_at = command(proto::Override{50});
  g_.run_for(0.3 + motion::ramp_time(1.0, 0.5, motion::ramp_bounds(envelope_, 1.0)) + 0.2);
  ASSERT_TRUE(accepted(0x49));
  EXPECT_EQ(accepted(0x49)->info, 50);
  EXPECT_EQ(g_.sys().controller().group().status().override_percent, 50);
  const std::uint32_t up_at = command(proto::Override{150});
  ASSERT_TRUE(g_.run_until([&] { return done(1).has_value(); }, 20.0)) << "no DONE";
  g_.run_for(0.1);
  EXPECT_EQ(done(1)->outcome, proto::Outcome::kCompleted);
  // Clamped to the job's headroom, and said so.
  EXPECT_EQ(g_.replies_of<proto::Accepted>().back().info, max_percent);
  const auto s = stream_of(1);
  expect_on_the_plan(s);
  // The first change reaches the stream within the lead; the rate then reaches 50 %, then the
  // clamped top.
  const std::size_t i_down = first_change(s, down_at, 1.0);
  ASSERT_LT(i_down, s.size());
  EXPECT_LE(s[i_down].index - down_at, lead() + kWakeSlack);
  double lowest = 1.0, highest = 0.0;
  for (std::size_t i = i_down; i < s.size(); ++i) {
    if (s[i].index < up_at) lowest = std::min(lowest, s[i].rate);
    highest = std::max(highest, s[i].rate);
  }
  EXPECT_NEAR(lowest, 0.5, 1e-12);
  EXPECT_NEAR(highest, max_percent / 100.0, 1e-12);
  // DONE completed counts real time: longer than the plan at its own pace would have taken.
  EXPECT_GT(done(1)->elapsed_ms, plan_.duration() * 1000.0 + 100.0);
  EXPECT_NEAR(done(1)->elapsed_ms, s.back().index * g_.sys().period_s() * 1000.0, 1.0);
}

TEST_F(Feed, HoldComesToRestWithinTheRampTimeAndResumeContinuesThePath) {
  start();
  const double ramp = motion::ramp_time(1.0, 0.0, motion::ramp_bounds(envelope_, 1.0));
  ASSERT_GT(ramp, 0.0);
  ASSERT_LT(ramp, 2.0);
  const std::uint32_t hold_at = command(proto::Hold{0});
  ASSERT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kHeld; }, 1.0));
  ASSERT_TRUE(accepted(0x47));
  g_.run_for(0.25 + ramp + 0.5);
  EXPECT_EQ(g_.state(), motion::State::kHeld);
  // PROGRESS goes on while held, state 8, elapsed in real time.
  std::optional<proto::Progress> held_progress;
  for (const auto& p : g_.replies_of<proto::Progress>()) {
    if (p.state == proto::StateCode::kHeld) held_progress = p;
  }
  ASSERT_TRUE(held_progress);
  const double held_t = g_.sys().shared().commanded.read().t;
  EXPECT_LT(held_t, plan_.duration());
  const std::uint32_t resume_at = command(proto::Resume{1});
  ASSERT_TRUE(g_.run_until([&] { return done(1).has_value(); }, 20.0)) << "no DONE";
  EXPECT_EQ(done(1)->outcome, proto::Outcome::kCompleted);
  const auto s = stream_of(1);
  expect_on_the_plan(s);
  const std::size_t i0 = first_change(s, hold_at, 1.0);
  ASSERT_LT(i0, s.size());
  EXPECT_LE(s[i0].index - hold_at, lead() + kWakeSlack) << "HOLD took effect late";
  // At rest: the feed 0 with r' = 0 too, so no jerk (the last sample of the ramp may have r = 0
  // and still r'' > 0).
  auto at_rest = [](const Setpoint& p) {
    bool rest = p.rate == 0.0;
    for (int a = 0; a < 3; ++a) rest = rest && p.jerk[a] == 0.0 && p.acceleration[a] == 0.0;
    return rest;
  };
  std::size_t i1 = i0;
  while (i1 < s.size() && !at_rest(s[i1])) ++i1;
  ASSERT_LT(i1, s.size()) << "never at rest";
  // At rest within the computed ramp time: the first sample at or after its end.
  const double took = (s[i1].index - s[i0].index + 1) * g_.sys().period_s();
  EXPECT_LE(took, ramp + 2 * g_.sys().period_s());
  EXPECT_GE(took, ramp - g_.sys().period_s());
  // Held: at rest on the planned path, v = a = j = 0, until RESUME took effect (its first sample
  // still has r = r' = 0, but r'' > 0: jerk).
  std::size_t i2 = i1;
  while (i2 < s.size() && at_rest(s[i2])) ++i2;
  ASSERT_LT(i2, s.size());
  EXPECT_GE(s[i2].index, resume_at);
  EXPECT_LE(s[i2].index - resume_at, lead() + kWakeSlack);
  for (std::size_t i = i1; i < i2; ++i) {
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(s[i].position[a], s[i1].position[a]);
      ASSERT_EQ(s[i].velocity[a], 0.0);
      ASSERT_EQ(s[i].acceleration[a], 0.0);
      ASSERT_EQ(s[i].jerk[a], 0.0);
    }
  }
  EXPECT_GT(i2 - i1, 400u);  // held for a while
  EXPECT_EQ(s.back().rate, 1.0);
  EXPECT_EQ(s.back().t, plan_.duration());  // the whole path, to its end
}

TEST_F(Feed, StopWhileHeldEndsTheJobStopped) {
  start();
  command(proto::Hold{1});
  g_.run_for(0.3 + motion::ramp_time(1.0, 0.0, motion::ramp_bounds(envelope_, 1.0)) + 0.3);
  ASSERT_EQ(g_.state(), motion::State::kHeld);
  command(proto::Stop{0});
  ASSERT_TRUE(g_.run_until([&] { return done(1).has_value(); }, 5.0)) << "no DONE";
  EXPECT_EQ(done(1)->outcome, proto::Outcome::kStopped);
  EXPECT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kStandstill; }, 2.0));
  // DONE counts real time, the hold included.
  EXPECT_GT(done(1)->elapsed_ms, 600u);
}

TEST_F(Feed, AbortWhileHoldingEndsTheJobAborted) {
  start();
  command(proto::Hold{0});
  g_.run_for(0.1);
  command(proto::Abort{1});
  ASSERT_TRUE(g_.run_until([&] { return done(1).has_value(); }, 5.0)) << "no DONE";
  EXPECT_EQ(done(1)->outcome, proto::Outcome::kAborted);
}

// A HOLD within the ring's lead of the job's end comes too late to act (every setpoint is queued):
// the job completes, and the hold ends with it, so the next job moves.
TEST_F(Feed, AHoldTooLateForTheJobEndsWithItAndTheNextJobMoves) {
  start();
  ASSERT_TRUE(g_.run_until(
      [&] { return g_.sys().shared().commanded.read().t > plan_.duration() - 0.1; }, 10.0));
  command(proto::Hold{0});
  ASSERT_TRUE(g_.run_until([&] { return done(1).has_value(); }, 5.0)) << "no DONE";
  EXPECT_EQ(done(1)->outcome, proto::Outcome::kCompleted);
  ASSERT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kStandstill; }, 2.0));
  proto::BusJob back = job_with_headroom(2);
  back.request.via_points.colwise().reverseInPlace();
  g_.sys().controller().submit_job(std::move(back));
  ASSERT_TRUE(g_.run_until([&] { return done(2).has_value(); }, 20.0)) << "job 2 never ended";
  EXPECT_EQ(done(2)->outcome, proto::Outcome::kCompleted);
}

// The example job (the demo's, examples/pick-and-place.toml) is planned with the machine's own
// limits: no global headroom at 100 %. HOLD is accepted all the same, the log announces when the
// axes are at rest, they are at rest on the path by then, and RESUME completes the job. Every
// setpoint keeps the machine limits (the harness checks p, v, a, j and the differences).
class FeedAtTheLimits : public ::testing::TestWithParam<bool> {};

TEST_P(FeedAtTheLimits, TheDemoJobIsHeldAtRestWithinTheAnnouncedTimeAndResumeCompletesIt) {
  // true: the job's laid-out record is kept (the search runs on it); false: as gantryd runs
  // without --record, the search lays out the windows ahead itself.
  const bool keep = GetParam();
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(256);
  auto log = std::make_shared<spdlog::logger>("feed_at_the_limits", sink);
  Gantry g(config_with({}), {}, log, {}, keep);
  g.start_moving();
  // The plan, to check the stream against: the daemon's record, or the same job planned here.
  std::optional<Trajectory> plan = g.sys().streamer().last_started();
  if (!keep) {
    ASSERT_FALSE(plan);
    auto job = parse_job_file(
        read(std::string(GANTRY_SOURCE_DIR) + "/examples/pick-and-place.toml"), "job");
    ASSERT_TRUE(job);
    auto p = plan_time_optimal(job.value().request);
    ASSERT_TRUE(p) << p.error().message;
    plan = p.value().trajectory;
  }
  ASSERT_TRUE(plan);
  std::vector<double> peak[3];
  for (int d = 0; d < 3; ++d) {
    for (int a = 0; a < 3; ++a) {
      const ValueRange r = trajectory_range(*plan, a, static_cast<Derivative>(d + 1));
      peak[d].push_back(std::max(std::fabs(r.min), std::fabs(r.max)));
    }
  }
  const auto global =
      motion::feed_envelope(peak[0], peak[1], peak[2], g.sys().config().machine().limits);
  ASSERT_LT(global.max_rate, 1.0) << "the example job should use a machine limit to the full";
  const std::uint32_t hold_at = g.sys().shared().commanded.read().index;
  g.sys().controller().command(proto::Hold{0});
  ASSERT_TRUE(g.run_until([&] { return g.state() == motion::State::kHeld; }, 1.0));
  bool accepted = false;
  for (const auto& r : g.replies_of<proto::Accepted>()) accepted = accepted || r.command == 0x47;
  for (const auto& r : g.replies_of<proto::Rejected>()) EXPECT_NE(r.command, 0x47) << "refused";
  ASSERT_TRUE(accepted);
  // The announcement: "job 1: hold from job time X s, at 0 % after Y s: ...".
  double announced = -1.0, from_t = -1.0;
  std::string announcement;
  ASSERT_TRUE(g.run_until(
      [&] {
        for (const auto& line : sink->last_formatted()) {
          const auto at = line.find("job 1: hold from job time ");
          if (at == std::string::npos) continue;
          if (std::sscanf(line.c_str() + at, "job 1: hold from job time %lf s, at 0 %% after %lf s",
                          &from_t, &announced) == 2) {
            announcement = line.substr(at);
            return true;
          }
        }
        return false;
      },
      2.0))
      << "no announcement of the hold in the log";
  ASSERT_GT(announced, 0.0);
  std::printf("the demo job (global max rate %.2f): %s", global.max_rate, announcement.c_str());
  const double dt = g.sys().period_s();
  const std::size_t lead = static_cast<std::size_t>(g.sys().config().lead_ms * 1e-3 / dt);
  g.run_for(announced + lead * dt + 0.5);
  ASSERT_EQ(g.state(), motion::State::kHeld);
  std::vector<Setpoint> s;
  for (const auto& e : g.trace()) {
    if (e.from_ring && e.setpoint.job_id == 1) s.push_back(e.setpoint);
  }
  // At rest: rate 0 and no acceleration or jerk left. The first such setpoint is at most the
  // announced time after the setpoint the hold was computed for, which is at most the lead
  // (plus the wake-up slack) after the command.
  std::size_t i1 = 0;
  while (i1 < s.size() &&
         !(s[i1].index >= hold_at && s[i1].rate == 0.0 && s[i1].acceleration[0] == 0.0 &&
           s[i1].jerk[0] == 0.0 && s[i1].acceleration[1] == 0.0 && s[i1].jerk[1] == 0.0 &&
           s[i1].acceleration[2] == 0.0 && s[i1].jerk[2] == 0.0)) {
    ++i1;
  }
  ASSERT_LT(i1, s.size()) << "never at rest";
  const double took = (s[i1].index - hold_at) * dt;
  EXPECT_LE(took, announced + (lead + 50 + 2) * dt) << [&] {
    std::string all;
    for (const auto& line : sink->last_formatted()) all += line;
    return all;
  }();
  // The computed time is honest: the rest setpoint is the cycle at or after it, counted from the
  // setpoint the hold was computed for (the one at the announced job time; the log has ms).
  std::size_t i0 = 0;
  while (i0 < i1 && std::fabs(s[i0].t - from_t) > 0.6e-3) ++i0;
  ASSERT_LT(i0, i1) << "no setpoint at the announced job time " << from_t;
  EXPECT_NEAR((s[i1].index - s[i0].index) * dt, announced, 2 * dt);
  for (std::size_t i = i1; i < s.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(s[i].position[a], s[i1].position[a]) << "moved while held";
      ASSERT_EQ(s[i].velocity[a], 0.0);
    }
  }
  // On the path: every setpoint is the plan at its job time.
  for (const auto& p : s) {
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(p.position[a], plan->state(a, p.t).p, 1e-9);
  }
  EXPECT_LT(s[i1].t, plan->duration());
  g.sys().controller().command(proto::Resume{0});
  ASSERT_TRUE(g.run_until(
      [&] {
        for (const auto& d : g.replies_of<proto::Done>()) {
          if (d.job == 1) return true;
        }
        return false;
      },
      20.0))
      << "no DONE after RESUME";
  EXPECT_EQ(g.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
  s.clear();
  for (const auto& e : g.trace()) {
    if (e.from_ring && e.setpoint.job_id == 1) s.push_back(e.setpoint);
  }
  EXPECT_NEAR(s.back().t, plan->duration(), 1e-9);  // the whole path, to its end
}

INSTANTIATE_TEST_SUITE_P(RecordKeptOrNot, FeedAtTheLimits, ::testing::Bool());

}  // namespace
}  // namespace gantry::runtime
