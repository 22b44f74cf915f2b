// JOG on the whole stack, in-process (gantry_harness.hpp): start, the dead-man's refresh and JOG 0;
// the dead-man's stop at rest within the stop time computed from the state it began in (to the
// cycle); a full-speed jog into a soft limit that never crosses it; JOG refused while a job runs
// and a job refused while jogging; a job after a jog that starts where the jog ended. Every
// setpoint the loop sent keeps the machine limits on p, v, a, j and the differences of the
// positions (the harness checks it at the end of every case), and the other axes hold.

#include <gtest/gtest.h>

#include <cmath>

#include "gantry/motion/jog.hpp"
#include "gantry_harness.hpp"

namespace gantry::runtime {
namespace {

class JogDaemon : public ::testing::Test {
 protected:
  JogDaemon() : g_(config_with({})) {}

  void ready() {
    ASSERT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kStandstill; }, 10.0))
        << "not ready";
  }
  // Sends JOG as from the bus; the jog cycle (the commanded index) when it was taken.
  std::uint32_t jog(std::uint8_t axis, double mm_s) {
    const std::uint32_t at = g_.sys().shared().commanded.read().index;
    g_.sys().controller().command(proto::Jog{axis, static_cast<std::int32_t>(mm_s * 100.0)});
    return at;
  }
  // JOG every 50 ms (twice the dead-man's rate) for `seconds`; the cycle of the last one.
  std::uint32_t keep_jogging(std::uint8_t axis, double mm_s, double seconds) {
    std::uint32_t at = 0;
    for (double t = 0.0; t < seconds; t += 0.05) {
      at = jog(axis, mm_s);
      g_.run_for(0.05);
    }
    return at;
  }
  std::optional<proto::Done> jog_done() {
    for (const auto& d : g_.replies_of<proto::Done>()) {
      if (proto::jog_ended(d)) return d;
    }
    return std::nullopt;
  }
  bool wait_jog_done(double seconds = 10.0) {
    return g_.run_until([&] { return jog_done().has_value(); }, seconds);
  }
  std::optional<proto::Rejected> rejected(std::uint8_t command_byte) {
    for (const auto& r : g_.replies_of<proto::Rejected>()) {
      if (r.command == command_byte) return r;
    }
    return std::nullopt;
  }
  // The recorded setpoints of the jog, in order.
  std::vector<SentSetpoint> jog_setpoints() const {
    std::vector<SentSetpoint> out;
    for (const auto& e : g_.trace()) {
      if (e.setpoint.flags & kJogSetpoint) out.push_back(e);
    }
    return out;
  }
  // The other axes hold their positions through the whole jog.
  void expect_others_hold(int axis) {
    const auto js = jog_setpoints();
    ASSERT_FALSE(js.empty());
    for (int a = 0; a < 3; ++a) {
      if (a == axis) continue;
      for (const auto& e : js) {
        ASSERT_EQ(e.setpoint.position[a], js.front().setpoint.position[a]) << "axis " << a;
        ASSERT_EQ(e.setpoint.velocity[a], 0.0) << "axis " << a;
        ASSERT_EQ(e.targets[a], js.front().targets[a]) << "axis " << a;
      }
    }
  }
  motion::JogLimits limits_of(int axis) {
    const auto& ax = g_.sys().config().axes[axis];
    return {ax.min_mm,       ax.max_mm,       ax.limits.v_max,
            ax.limits.a_max, ax.limits.j_max, g_.sys().config().jerk_ramp};
  }
  // JOG_DISTANCE as from the bus: by `um` at up to `mm_s` (in its 0.1 mm/s).
  void jog_distance(std::uint8_t axis, std::int32_t um, double mm_s) {
    const auto v = static_cast<std::int32_t>(std::lround(mm_s * 10.0)) *
                   proto::kJogDistanceVelocityStep * (um < 0 ? -1 : 1);
    g_.sys().controller().command(proto::Jog{axis, v, um});
  }
  // JOG_DISTANCE every 50 ms until the jog reports its end (or `seconds`).
  bool keep_jogging_distance(std::uint8_t axis, std::int32_t um, double mm_s,
                             double seconds = 10.0) {
    for (double t = 0.0; t < seconds && !jog_done(); t += 0.05) {
      jog_distance(axis, um, mm_s);
      g_.run_for(0.05);
    }
    return jog_done().has_value();
  }
  std::int32_t counts(int axis, double mm) {
    return *g_.sys().config().axes[axis].scale.to_counts(mm);
  }

  Gantry g_;
};

TEST_F(JogDaemon, StartRefreshAndVelocityZero) {
  ready();
  const double x0 = g_.sys().shared().commanded.read().position[0];
  keep_jogging(0, 40.0, 0.6);
  EXPECT_EQ(g_.state(), motion::State::kJogging);
  // STATUS says Jogging; x moves at the commanded velocity by now (its ramp takes 0.1 s).
  g_.drain();
  EXPECT_EQ(g_.sys().controller().group().status().state, proto::StateCode::kJogging);
  EXPECT_NEAR(g_.sys().shared().commanded.read().velocity[0], 40.0, 1e-9);
  jog(0, 0.0);
  ASSERT_TRUE(wait_jog_done());
  const auto d = *jog_done();
  EXPECT_EQ(d.outcome, proto::Outcome::kCompleted);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kAtRest);
  EXPECT_EQ(proto::jog_ended(d)->axis, 0);
  EXPECT_EQ(g_.state(), motion::State::kStandstill);
  const auto end = g_.sys().shared().commanded.read();
  EXPECT_GT(end.position[0] - x0, 40.0 * 0.5);
  EXPECT_EQ(end.velocity[0], 0.0);
  expect_others_hold(0);
  // The last jog setpoint is at rest, exactly.
  const auto js = jog_setpoints();
  EXPECT_EQ(js.back().setpoint.velocity[0], 0.0);
  EXPECT_EQ(js.back().setpoint.acceleration[0], 0.0);
  // PROGRESS during the jog said Jogging, job 0.
  bool progress = false;
  for (const auto& p : g_.replies_of<proto::Progress>()) {
    progress = progress || (p.job == 0 && p.state == proto::StateCode::kJogging);
  }
  EXPECT_TRUE(progress);
}

TEST_F(JogDaemon, DeadmanStopsWithinTheComputedStopTime) {
  ready();
  const std::uint64_t missed_before = g_.sys().shared().overruns.load();
  const std::uint32_t last = keep_jogging(1, 150.0, 0.5);
  ASSERT_TRUE(wait_jog_done());
  // The dead-man runs on the clock; a setpoint's index counts the cycles that ran. Periods the
  // loop missed (late wake-ups under load) pass on the clock without an index of their own.
  const auto missed = static_cast<double>(g_.sys().shared().overruns.load() - missed_before);
  const auto d = *jog_done();
  EXPECT_EQ(d.outcome, proto::Outcome::kStopped);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kDeadman);
  const auto js = jog_setpoints();
  std::size_t first_stop = 0;
  while (first_stop < js.size() && !(js[first_stop].setpoint.flags & kJogStopping)) ++first_stop;
  ASSERT_GT(first_stop, 0u);
  ASSERT_LT(first_stop, js.size());
  // The dead-man expired deadman_ms (200 cycles) after the loop took the last JOG (the cycle
  // after `last`, give or take the housekeeping pass that carried it).
  const std::uint32_t expired = js[first_stop].setpoint.index;
  const double deadman_cycles = g_.sys().config().jog_deadman_ms * 1e-3 / g_.sys().period_s();
  EXPECT_GE(expired, last + deadman_cycles - missed) << missed << " periods missed";
  EXPECT_LE(expired, last + deadman_cycles + 10);
  // At rest within the stop time of the state the stop began in, to the cycle.
  const Setpoint& from = js[first_stop - 1].setpoint;
  const motion::JogLimits l = limits_of(1);
  const auto ramp = motion::plan_velocity_ramp(from.position[1], from.velocity[1],
                                               from.acceleration[1], 0.0, l.a_max, l.j_max);
  // The generator counts its time on the ramp as a sum of periods, which may land just below a
  // whole number of cycles: one cycle more than ceil(stop time / cycle) at most.
  const auto cycles = static_cast<std::size_t>(std::ceil(ramp.duration() / g_.sys().period_s()));
  EXPECT_LE(js.size() - first_stop, cycles + 1) << "stop time " << ramp.duration() << " s";
  EXPECT_EQ(js.back().setpoint.velocity[1], 0.0);
  EXPECT_NEAR(js.back().setpoint.position[1], ramp.state(ramp.duration()).p, 1e-6);
  expect_others_hold(1);
}

TEST_F(JogDaemon, SoftLimitIsNeverCrossed) {
  ready();
  const double max_mm = g_.sys().config().axes[2].max_mm;
  // z at its full velocity towards max_mm, the dead-man refreshed all the way.
  for (int i = 0; i < 200 && !jog_done(); ++i) {
    jog(2, 225.0);
    g_.run_for(0.05);
  }
  ASSERT_TRUE(jog_done());
  const auto d = *jog_done();
  EXPECT_EQ(d.outcome, proto::Outcome::kStopped);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kSoftLimit);
  double highest = -1e9;
  for (const auto& e : g_.trace()) highest = std::max(highest, e.setpoint.position[2]);
  EXPECT_LE(highest, max_mm);
  // It stops within about one cycle's travel of the limit (225 mm/s x 1 ms).
  EXPECT_GT(g_.sys().shared().commanded.read().position[2], max_mm - 0.5);
  // Stopped by the limit, the jog must be let go (JOG 0) before another one starts.
  jog(2, 10.0);
  g_.run_for(0.02);
  ASSERT_TRUE(rejected(0x50));
  EXPECT_EQ(rejected(0x50)->code, proto::ProtocolError::kJogNotReleased);
  jog(2, 0.0);
  // A JOG further on from there creeps closer and stops at the limit again, still inside it.
  const double first = g_.sys().shared().commanded.read().position[2];
  const std::size_t dones = g_.replies_of<proto::Done>().size();
  for (int i = 0; i < 40 && g_.replies_of<proto::Done>().size() == dones; ++i) {
    jog(2, 10.0);
    g_.run_for(0.05);
  }
  ASSERT_EQ(g_.replies_of<proto::Done>().size(), dones + 1);
  EXPECT_EQ(proto::jog_ended(g_.replies_of<proto::Done>().back())->why, proto::JogEnd::kSoftLimit);
  const double second = g_.sys().shared().commanded.read().position[2];
  EXPECT_GE(second, first);
  EXPECT_LE(second, max_mm);
  for (const auto& e : g_.trace()) EXPECT_LE(e.setpoint.position[2], max_mm);
  // Back is fine, once let go.
  jog(2, 0.0);
  jog(2, -10.0);
  g_.run_for(0.02);
  EXPECT_EQ(g_.state(), motion::State::kJogging);
  expect_others_hold(2);
}

TEST_F(JogDaemon, RefusedWhileAJobRunsAndJobsRefusedWhileJogging) {
  g_.start_moving();
  jog(0, 10.0);
  g_.run_for(0.02);
  ASSERT_TRUE(rejected(0x50));
  EXPECT_EQ(rejected(0x50)->code, proto::ProtocolError::kWrongState);
  EXPECT_EQ(rejected(0x50)->index, static_cast<std::uint16_t>(proto::StateCode::kDiscreteMotion));
  ASSERT_TRUE(g_.run_until([&] { return g_.state() == motion::State::kStandstill; }, 15.0));
  jog(0, -10.0);
  g_.run_for(0.05);
  ASSERT_EQ(g_.state(), motion::State::kJogging);
  g_.submit_short_move(2);
  g_.run_for(0.02);
  ASSERT_TRUE(rejected(0x40));
  EXPECT_EQ(rejected(0x40)->code, proto::ProtocolError::kWrongState);
  EXPECT_EQ(rejected(0x40)->index, static_cast<std::uint16_t>(proto::StateCode::kJogging));
  g_.sys().controller().command(proto::Stop{0});
  ASSERT_TRUE(wait_jog_done());
  EXPECT_EQ(proto::jog_ended(*jog_done())->why, proto::JogEnd::kStop);
  EXPECT_EQ(g_.state(), motion::State::kStandstill);
}

TEST_F(JogDaemon, AJobAfterAJogStartsWhereTheJogEnded) {
  ready();
  keep_jogging(0, 60.0, 0.4);
  jog(0, 0.0);
  ASSERT_TRUE(wait_jog_done());
  const auto at = g_.sys().shared().commanded.read();
  const std::size_t from = g_.record_size(0);
  g_.submit_short_move(2);
  ASSERT_TRUE(g_.run_until(
      [&] {
        for (const auto& d : g_.replies_of<proto::Done>()) {
          if (d.job == 2) return true;
        }
        return false;
      },
      15.0));
  EXPECT_EQ(g_.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
  g_.run_for(0.2);  // the drives' record settles at the job's end
  // The job's first setpoint is one cycle's motion from where the jog left every axis.
  for (const auto& e : g_.trace()) {
    if (!e.from_ring || e.setpoint.job_id != 2) continue;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(e.setpoint.position[a], at.position[a], 1e-3) << a;
    break;
  }
  // And the drive saw no step (the harness checks every setpoint's differences as well).
  const auto [step, rest] = g_.targets_after(0, from > 0 ? from - 1 : 0);
  EXPECT_LE(step, 225.0 * g_.sys().period_s() * 1.01);
  EXPECT_TRUE(rest);
}

// A jog by distance ends exactly at start + D (the drive's last target, to the count), within the
// move's computed time to the cycle, every setpoint within the limits (the harness), the other
// axes held.
TEST_F(JogDaemon, DistanceJogEndsExactlyAtTheTargetWithinItsTime) {
  ready();
  const double y0 = g_.sys().shared().commanded.read().position[1];
  const std::int32_t um = 123'457;  // 123.457 mm at up to 180 mm/s
  const motion::RestToRest move = motion::plan_rest_to_rest(y0, um * 1e-3, 180.0, limits_of(1));
  const std::size_t from = g_.record_size(1);
  ASSERT_TRUE(keep_jogging_distance(1, um, 180.0));
  const auto d = *jog_done();
  EXPECT_EQ(d.outcome, proto::Outcome::kCompleted);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kDistanceReached);
  EXPECT_EQ(proto::jog_ended(d)->axis, 1);
  EXPECT_EQ(g_.state(), motion::State::kStandstill);
  const auto js = jog_setpoints();
  ASSERT_FALSE(js.empty());
  const double target = y0 + um * 1e-3;
  EXPECT_EQ(js.back().setpoint.position[1], target);
  EXPECT_EQ(js.back().targets[1], counts(1, target));
  EXPECT_EQ(js.back().setpoint.velocity[1], 0.0);
  EXPECT_EQ(js.back().setpoint.acceleration[1], 0.0);
  EXPECT_EQ(js.back().setpoint.jerk[1], 0.0);
  EXPECT_EQ(g_.sys().shared().commanded.read().position[1], target);
  // One setpoint per cycle of the move: ceil(T / cycle), or one more where the sum of the
  // periods lands just below a whole cycle.
  const auto cycles = static_cast<std::size_t>(std::ceil(move.duration() / g_.sys().period_s()));
  EXPECT_GE(js.size(), cycles) << "move " << move.duration() << " s";
  EXPECT_LE(js.size(), cycles + 1) << "move " << move.duration() << " s";
  for (const auto& e : js) {
    ASSERT_GE(e.setpoint.position[1], y0);
    ASSERT_LE(e.setpoint.position[1], target);
  }
  expect_others_hold(1);
  g_.run_for(0.1);  // the drive's record: it ends at the target's count, at rest
  const auto [step, rest] = g_.targets_after(1, from);
  EXPECT_LE(step, 180.0 * g_.sys().period_s() * 1.01);
  EXPECT_TRUE(rest);
  {
    std::lock_guard lock(g_.sim().mutex());
    EXPECT_EQ(g_.sim().network().drives()[1]->record().samples().back().target, counts(1, target));
  }
  // Reached, it is latched like a stopped jog: a refresh still on its way would start the same
  // move again from the target. JOG 0 lets it go.
  jog_distance(1, um, 180.0);
  g_.run_for(0.02);
  ASSERT_TRUE(rejected(0x51));
  EXPECT_EQ(rejected(0x51)->code, proto::ProtocolError::kJogNotReleased);
  EXPECT_EQ(rejected(0x51)->index, static_cast<std::uint16_t>(proto::JogEnd::kDistanceReached));
  jog(1, 0.0);
  jog_distance(1, 1'000, 50.0);
  g_.run_for(0.02);
  EXPECT_EQ(g_.state(), motion::State::kJogging);
}

// Without its refresh the move ramps to rest on the stop ramp, at rest within the stop time of
// the state the stop began in (to the cycle), short of the target.
TEST_F(JogDaemon, DistanceJogStopsByTheDeadmanWithinTheStopTime) {
  ready();
  const double x0 = g_.sys().shared().commanded.read().position[0];
  jog_distance(0, 250'000, 200.0);  // 1.3 s of motion, refreshed never
  ASSERT_TRUE(wait_jog_done());
  const auto d = *jog_done();
  EXPECT_EQ(d.outcome, proto::Outcome::kStopped);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kDeadman);
  const auto js = jog_setpoints();
  std::size_t first_stop = 0;
  while (first_stop < js.size() && !(js[first_stop].setpoint.flags & kJogStopping)) ++first_stop;
  ASSERT_GT(first_stop, 0u);
  ASSERT_LT(first_stop, js.size());
  // The dead-man expired deadman_ms after the JOG_DISTANCE (and overruns can only shorten that
  // count of cycles).
  const double deadman_cycles = g_.sys().config().jog_deadman_ms * 1e-3 / g_.sys().period_s();
  EXPECT_LE(js[first_stop].setpoint.index, deadman_cycles + 10);
  const Setpoint& from = js[first_stop - 1].setpoint;
  const motion::JogLimits l = limits_of(0);
  const auto ramp = motion::plan_velocity_ramp(from.position[0], from.velocity[0],
                                               from.acceleration[0], 0.0, l.a_max, l.j_max);
  const auto cycles = static_cast<std::size_t>(std::ceil(ramp.duration() / g_.sys().period_s()));
  EXPECT_LE(js.size() - first_stop, cycles + 1) << "stop time " << ramp.duration() << " s";
  EXPECT_EQ(js.back().setpoint.velocity[0], 0.0);
  EXPECT_NEAR(js.back().setpoint.position[0], ramp.state(ramp.duration()).p, 1e-6);
  EXPECT_GT(js.back().setpoint.position[0], x0);
  EXPECT_LT(js.back().setpoint.position[0], x0 + 250.0);
  expect_others_hold(0);
}

// STOP mid-move: the stop ramp, DONE stopped / STOP, latched; JOG 0 mid-move: the stop ramp too,
// DONE stopped / JOG 0, not latched.
TEST_F(JogDaemon, DistanceJogEndsShortByStopOrJogZero) {
  ready();
  const double z0 = g_.sys().shared().commanded.read().position[2];
  for (int i = 0; i < 6; ++i) {
    jog_distance(2, 40'000, 100.0);
    g_.run_for(0.05);
  }
  g_.sys().controller().command(proto::Stop{0});
  ASSERT_TRUE(wait_jog_done());
  EXPECT_EQ(jog_done()->outcome, proto::Outcome::kStopped);
  EXPECT_EQ(proto::jog_ended(*jog_done())->why, proto::JogEnd::kStop);
  const double z1 = g_.sys().shared().commanded.read().position[2];
  EXPECT_GT(z1, z0);
  EXPECT_LT(z1, z0 + 40.0);
  jog_distance(2, 40'000, 100.0);
  g_.run_for(0.02);
  ASSERT_TRUE(rejected(0x51));
  EXPECT_EQ(rejected(0x51)->code, proto::ProtocolError::kJogNotReleased);
  jog(2, 0.0);
  const std::size_t dones = g_.replies_of<proto::Done>().size();
  for (int i = 0; i < 4; ++i) {
    jog_distance(2, -30'000, 100.0);
    g_.run_for(0.05);
  }
  EXPECT_EQ(g_.state(), motion::State::kJogging);
  // Another JOG_DISTANCE while it runs, or a JOG by velocity, is refused; JOG 0 lets it go.
  jog_distance(2, -20'000, 100.0);
  jog(2, -50.0);
  g_.run_for(0.02);
  std::size_t wrong_state = 0;
  for (const auto& r : g_.replies_of<proto::Rejected>()) {
    wrong_state +=
        (r.command == 0x51 || r.command == 0x50) && r.code == proto::ProtocolError::kWrongState;
  }
  EXPECT_EQ(wrong_state, 2u);
  jog(2, 0.0);
  ASSERT_TRUE(g_.run_until([&] { return g_.replies_of<proto::Done>().size() > dones; }, 5.0));
  const auto d = g_.replies_of<proto::Done>().back();
  EXPECT_EQ(d.outcome, proto::Outcome::kStopped);
  EXPECT_EQ(proto::jog_ended(d)->why, proto::JogEnd::kAtRest);
  const double z2 = g_.sys().shared().commanded.read().position[2];
  EXPECT_LT(z2, z1);
  EXPECT_GT(z2, z1 - 30.0);
  jog_distance(2, 1'000, 50.0);  // not latched
  g_.run_for(0.02);
  EXPECT_EQ(g_.state(), motion::State::kJogging);
  expect_others_hold(2);
}

TEST_F(JogDaemon, DistanceJogBeyondASoftLimitIsRefusedAndNothingMoves) {
  ready();
  const auto& ax = g_.sys().config().axes[0];
  const double x0 = g_.sys().shared().commanded.read().position[0];
  const auto beyond = static_cast<std::int32_t>(std::lround((ax.max_mm - x0) * 1000.0)) + 1;
  jog_distance(0, beyond, 100.0);
  g_.run_for(0.05);
  ASSERT_TRUE(rejected(0x51));
  EXPECT_EQ(rejected(0x51)->code, proto::ProtocolError::kOutsideSoftLimits);
  EXPECT_EQ(rejected(0x51)->field, 2);
  EXPECT_EQ(rejected(0x51)->index, 0);
  EXPECT_TRUE(jog_setpoints().empty());
  EXPECT_EQ(g_.state(), motion::State::kStandstill);
  // Above the machine's velocity: refused too (field 6, the velocity).
  jog_distance(0, 1'000, ax.limits.v_max + 1.0);
  g_.run_for(0.05);
  bool above = false;
  for (const auto& r : g_.replies_of<proto::Rejected>()) {
    above = above || (r.command == 0x51 && r.code == proto::ProtocolError::kAboveMachineLimit &&
                      r.field == 6);
  }
  EXPECT_TRUE(above);
  EXPECT_TRUE(jog_setpoints().empty());
}

TEST_F(JogDaemon, AJobAfterADistanceJogStartsWithoutAStep) {
  ready();
  ASSERT_TRUE(keep_jogging_distance(0, 35'000, 120.0));
  EXPECT_EQ(proto::jog_ended(*jog_done())->why, proto::JogEnd::kDistanceReached);
  const auto at = g_.sys().shared().commanded.read();
  const std::size_t from = g_.record_size(0);
  g_.submit_short_move(2);
  ASSERT_TRUE(g_.run_until(
      [&] {
        for (const auto& d : g_.replies_of<proto::Done>()) {
          if (d.job == 2) return true;
        }
        return false;
      },
      15.0));
  EXPECT_EQ(g_.replies_of<proto::Done>().back().outcome, proto::Outcome::kCompleted);
  g_.run_for(0.2);
  for (const auto& e : g_.trace()) {
    if (!e.from_ring || e.setpoint.job_id != 2) continue;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(e.setpoint.position[a], at.position[a], 1e-3) << a;
    break;
  }
  const auto [step, rest] = g_.targets_after(0, from > 0 ? from - 1 : 0);
  EXPECT_LE(step, 225.0 * g_.sys().period_s() * 1.01);
  EXPECT_TRUE(rest);
}

}  // namespace
}  // namespace gantry::runtime
