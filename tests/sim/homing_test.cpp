// Homing in gantry-sim: the methods (sim/homing.hpp) against an ideal axis, each finding the
// switch edge or index pulse CiA 402 names; then the drive in mode 6 over SDO: speeds and
// acceleration honoured, statusword bits 10 / 12 / 13, the position redefined by 0x607C, the
// homing error when no switch lies within the travel, and CSP again from where it stands.
#include "gantry/sim/homing.hpp"

#include <cmath>

#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

HomingSensors sensors() {
  HomingSensors s;
  s.negative_limit_mm = -100.0;
  s.positive_limit_mm = 400.0;
  s.home_switch_mm = 50.0;
  s.index_pitch_mm = 5.0;
  s.index_phase_mm = 1.0;  // pulses at ..., -99, ..., 46, 51, ..., 96, 101, ..., 396
  return s;
}

struct HomingRun {
  HomingStatus status;
  double home;
  double max_speed;
  double max_accel;
};

// The method from `start` with the axis following its demand exactly.
HomingRun run(int method, double start, const HomingSensors& s = sensors()) {
  HomingMotion h;
  HomingSpeeds speeds;  // 20 / 2 mm/s, 200 mm/s^2
  h.start(method, speeds, s, start);
  const double dt = 1e-4;
  double x = start, v = 0.0, max_v = 0.0, max_a = 0.0;
  for (int i = 0; i < 2'000'000 && !(h.status() != HomingStatus::kInProgress && h.at_rest()); ++i) {
    const double next = h.step(x, dt);
    const double v_next = (next - x) / dt;
    max_v = std::max(max_v, std::abs(v_next));
    max_a = std::max(max_a, std::abs(v_next - v) / dt);
    v = v_next;
    x = next;
  }
  return {h.status(), h.home_mm(), max_v, max_a};
}

TEST(HomingMethods, EachFindsItsEdgeOrPulse) {
  struct Case {
    int method;
    double start;
    double home;
  };
  const Case cases[] = {
      {17, 100, -100}, {18, 100, 400}, {1, 100, -99},      {2, 100, 396},  // limit switches
      {19, 100, 50},   {19, 0, 50},    {20, 100, 50},      {20, 0, 50},    // positive home switch
      {21, 100, 50},   {21, 0, 50},    {22, 100, 50},      {22, 0, 50},    // negative home switch
      {3, 100, 46},    {4, 0, 51},     {5, 0, 51},         {6, 100, 46},   // ... with index pulse
      {33, 100, 96},   {34, 100, 101}, {35, 123.4, 123.4}, {37, -7, -7},
  };
  for (const Case& c : cases) {
    const HomingRun r = run(c.method, c.start);
    EXPECT_EQ(r.status, HomingStatus::kAttained) << "method " << c.method << " from " << c.start;
    // The final approach at 2 mm/s finds the edge within one sub-step (0.2 um).
    EXPECT_NEAR(r.home, c.home, 1e-3) << "method " << c.method << " from " << c.start;
    EXPECT_LE(r.max_speed, 20.0 + 1e-9) << c.method;
    EXPECT_LE(r.max_accel, 200.0 * (1 + 1e-6)) << c.method;
  }
}

TEST(HomingMethods, NoSwitchWithinTheTravelIsAHomingError) {
  HomingSensors s = sensors();
  s.home_switch_mm = 500.0;  // beyond the positive limit switch
  EXPECT_EQ(run(19, 100, s).status, HomingStatus::kError);
  EXPECT_EQ(run(20, 100, s).status, HomingStatus::kError);
  HomingSensors no_index = sensors();
  no_index.index_pitch_mm = 0.0;
  EXPECT_EQ(run(34, 100, no_index).status, HomingStatus::kError);  // runs onto the limit
  EXPECT_EQ(run(36, 100).status, HomingStatus::kError);            // reserved method
}

TEST(HomingMethods, InterruptStopsOnTheRampWithoutAHome) {
  HomingMotion h;
  h.start(19, HomingSpeeds{}, sensors(), 0.0);
  double x = 0.0;
  for (int i = 0; i < 5000; ++i) x = h.step(x, 1e-4);  // 0.5 s: at speed
  EXPECT_GT(std::abs(h.velocity()), 10.0);
  h.interrupt();
  for (int i = 0; i < 5000 && !h.at_rest(); ++i) x = h.step(x, 1e-4);
  EXPECT_EQ(h.status(), HomingStatus::kInterrupted);
  EXPECT_TRUE(h.at_rest());
}

// --- the drive in mode 6 -------------------------------------------------------------------

DriveConfig homing_drive() {
  DriveConfig c = bench_config();
  c.sensors = sensors();
  c.axis.initial_position_mm = 100.0;
  return c;
}

void configure(Bench& b, int method, std::int32_t offset) {
  ASSERT_EQ(b.write(0x6098, 0, static_cast<std::uint32_t>(method), 1), 0u);
  ASSERT_EQ(b.write(0x6099, 1, 20'000, 4), 0u);   // 20 mm/s
  ASSERT_EQ(b.write(0x6099, 2, 2'000, 4), 0u);    // 2 mm/s
  ASSERT_EQ(b.write(0x609A, 0, 200'000, 4), 0u);  // 200 mm/s^2
  ASSERT_EQ(b.write(0x607C, 0, static_cast<std::uint32_t>(offset), 4), 0u);
  ASSERT_EQ(b.write(0x6060, 0, 6, 1), 0u);
  ASSERT_EQ(b.read(0x6061, 0).value, 6);
}

TEST(DriveHoming, HomeSwitchMethodRedefinesThePositionWithinTheSpeeds) {
  Bench b(homing_drive());
  b.enable_csp_by_sdo();
  configure(b, 19, 1234);
  EXPECT_EQ(b.drive.statusword() & 0x3400, 0x0400) << "not started: target reached only";
  ASSERT_EQ(b.write(0x6040, 0, 0x1F, 2), 0u);
  EXPECT_EQ(b.drive.statusword() & 0x3400, 0) << "in progress";
  double max_v = 0.0;
  int ms = 0;
  for (; ms < 60'000 && (b.drive.statusword() & 0x1400) != 0x1400; ++ms) {
    b.run_ms(1);
    max_v = std::max(max_v, std::abs(b.drive.axis().rigid_velocity()));
  }
  ASSERT_EQ(b.drive.statusword() & 0x3400, 0x1400) << "attained and at rest, after " << ms;
  // The loop's lag overshoots the demand's speed by little.
  EXPECT_LE(max_v, 20.0 * 1.02);
  EXPECT_GT(max_v, 19.0);  // and the search ran at the speed to the switch
  // The home switch edge (50 mm) now reads 1234 counts. The axis stopped past it by the loop's
  // lag and the ramp (about 0.04 mm); the encoder also sees the beam's swing (a few counts).
  const double at_mm = b.drive.axis().rigid_position();
  EXPECT_NEAR(b.drive.actual_position(), 1234 + std::lround((at_mm - 50.0) * 1000.0), 10);
  EXPECT_NEAR(b.drive.actual_position(), 1234, 60);
  // Back to CSP holding the actual position: the axis does not move.
  const std::int32_t actual = b.drive.actual_position();
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  ASSERT_EQ(b.read(0x6061, 0).value, 8);
  b.nmt(0x01);
  for (int i = 0; i < 200; ++i) {
    b.rpdo1(0x0F, actual);
    b.sync();
    b.run_ms(1);
  }
  // The carriage stays: it moves by no more than the beam's swing that the measured position,
  // now its target, carried (a few counts).
  EXPECT_NEAR(b.drive.axis().rigid_position(), at_mm, 0.01);
  EXPECT_NEAR(b.drive.actual_position(), actual, 10);
  EXPECT_NE(b.drive.statusword() & 0x1000, 0) << "CSP: follows";
}

TEST(DriveHoming, CurrentPositionMethodIsAttainedAtOnce) {
  Bench b(homing_drive());
  b.enable_csp_by_sdo();
  configure(b, 37, -5000);
  ASSERT_EQ(b.write(0x6040, 0, 0x1F, 2), 0u);
  EXPECT_EQ(b.drive.statusword() & 0x3400, 0x1400);
  EXPECT_EQ(b.drive.actual_position(), -5000);
}

TEST(DriveHoming, NoSwitchWithinTheTravelSetsBit13AtRest) {
  DriveConfig c = homing_drive();
  c.sensors.home_switch_mm = 450.0;  // beyond the positive limit switch at 400
  Bench b(c);
  b.enable_csp_by_sdo();
  configure(b, 19, 0);
  ASSERT_EQ(b.write(0x6040, 0, 0x1F, 2), 0u);
  for (int ms = 0; ms < 60'000 && (b.drive.statusword() & 0x2400) != 0x2400; ++ms) b.run_ms(1);
  EXPECT_EQ(b.drive.statusword() & 0x3400, 0x2400) << "homing error, at rest";
  EXPECT_EQ(b.drive.home_shift_counts(), 0) << "no home taken";
  EXPECT_LT(b.drive.axis().rigid_position(), 402.0);  // stopped at the limit switch
}

TEST(DriveHoming, BitFourFallingInterrupts) {
  Bench b(homing_drive());
  b.enable_csp_by_sdo();
  configure(b, 17, 0);
  ASSERT_EQ(b.write(0x6040, 0, 0x1F, 2), 0u);
  b.run_ms(500);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  b.run_ms(500);
  EXPECT_EQ(b.drive.statusword() & 0x3400, 0x0400) << "interrupted, at rest";
  EXPECT_EQ(b.drive.home_shift_counts(), 0);
}

TEST(DriveHoming, UnsupportedMethodAndModeAreRefused) {
  Bench b(homing_drive());
  EXPECT_EQ(b.write(0x6098, 0, 36, 1), 0x06090030u);
  EXPECT_EQ(b.write(0x6098, 0, 7, 1), 0x06090030u);  // limit reversal methods: not simulated
  EXPECT_EQ(b.write(0x6060, 0, 1, 1), 0x06090030u);
  EXPECT_EQ(b.read(0x6502, 0).value, (1u << 7) | (1u << 5));
}

TEST(DriveHoming, ResetNodeForgetsTheHome) {
  Bench b(homing_drive());
  b.enable_csp_by_sdo();
  configure(b, 35, 777);
  ASSERT_EQ(b.write(0x6040, 0, 0x1F, 2), 0u);
  ASSERT_EQ(b.drive.actual_position(), 777);
  b.nmt(0x81);
  b.run_ms(1);
  EXPECT_EQ(b.drive.home_shift_counts(), 0);
  EXPECT_EQ(b.drive.actual_position(), 100'000);
}

}  // namespace
}  // namespace gantry::sim::test
