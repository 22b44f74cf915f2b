// CiA 402 state machine on the drive side.
#include "sim_test_util.hpp"

namespace gantry::sim::test {
namespace {

std::uint16_t sw(Bench& b) { return b.drive.statusword(); }

TEST(Cia402, EnableSequenceAndStatuswordValues) {
  Bench b;
  EXPECT_EQ(sw(b) & 0x4F, 0x40);
  ASSERT_EQ(b.write(0x6040, 0, 0x07, 2), 0u);  // switch on from switch on disabled: no transition
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
  ASSERT_EQ(b.write(0x6040, 0, 0x06, 2), 0u);
  EXPECT_EQ(sw(b) & 0x6F, 0x21);
  ASSERT_EQ(b.write(0x6040, 0, 0x07, 2), 0u);
  EXPECT_EQ(sw(b) & 0x6F, 0x23);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  EXPECT_EQ(sw(b) & 0x6F, 0x27);
  EXPECT_EQ(b.read(0x6041, 0).value & 0x6F, 0x27) << "0x6041 in the dictionary matches";
  EXPECT_EQ(sw(b) & 0x1000, 0) << "bit 12 only in CSP";
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  EXPECT_EQ(b.read(0x6061, 0).value, 8);
  EXPECT_NE(sw(b) & 0x1000, 0) << "CSP: follows the target";
  // Halt: bit 12 drops.
  ASSERT_EQ(b.write(0x6040, 0, 0x010F, 2), 0u);
  EXPECT_EQ(sw(b) & 0x1000, 0);
  ASSERT_EQ(b.write(0x6040, 0, 0x000F, 2), 0u);
  EXPECT_NE(sw(b) & 0x1000, 0);
  // Disable operation -> switched on; shutdown -> ready; disable voltage -> switch on disabled.
  ASSERT_EQ(b.write(0x6040, 0, 0x07, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchedOn);
  ASSERT_EQ(b.write(0x6040, 0, 0x06, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kReadyToSwitchOn);
  ASSERT_EQ(b.write(0x6040, 0, 0x00, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
}

TEST(Cia402, EnableOperationFromReadyGoesStraightThrough) {
  Bench b;
  ASSERT_EQ(b.write(0x6040, 0, 0x06, 2), 0u);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
}

TEST(Cia402, QuickStopFromOperationEnabledThenSwitchOnDisabled) {
  Bench b;
  b.enable_csp_by_sdo();
  ASSERT_EQ(b.write(0x6040, 0, 0x02, 2), 0u);
  EXPECT_EQ(sw(b) & 0x6F, 0x07);
  EXPECT_EQ(b.drive.state(), Cia402State::kQuickStopActive);
  b.run_ms(100);  // at rest already: option 2 ends in switch on disabled
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
}

TEST(Cia402, QuickStopOption6StaysAndCanReEnable) {
  Bench b;
  ASSERT_EQ(b.write(0x605A, 0, 6, 2), 0u);
  b.enable_csp_by_sdo();
  ASSERT_EQ(b.write(0x6040, 0, 0x02, 2), 0u);
  b.run_ms(500);
  EXPECT_EQ(b.drive.state(), Cia402State::kQuickStopActive);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
}

TEST(Cia402, QuickStopOption0DisablesAtOnce) {
  Bench b;
  ASSERT_EQ(b.write(0x605A, 0, 0, 2), 0u);
  b.enable_csp_by_sdo();
  ASSERT_EQ(b.write(0x6040, 0, 0x02, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
}

TEST(Cia402, QuickStopFromSwitchedOnDisables) {
  Bench b;
  ASSERT_EQ(b.write(0x6040, 0, 0x06, 2), 0u);
  ASSERT_EQ(b.write(0x6040, 0, 0x07, 2), 0u);
  ASSERT_EQ(b.write(0x6040, 0, 0x02, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
}

TEST(Cia402, FaultResetNeedsARisingEdgeOfBit7) {
  DriveConfig c = bench_config();
  c.fault_reaction_ns = 2 * kMs;
  Bench b(c);
  b.enable_csp_by_sdo();
  // Keep bit 7 high before the fault: a level is not an edge.
  ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kOperationEnabled) << "bit 7 outside fault: no command";
  b.drive.inject_fault(0x5530, b.now, b.out);
  EXPECT_EQ(sw(b) & 0x4F, 0x0F) << "fault reaction active";
  ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);
  EXPECT_EQ(b.drive.state(), Cia402State::kFaultReactionActive) << "no reset during the reaction";
  b.run_ms(3);
  EXPECT_EQ(sw(b) & 0x4F, 0x08);
  ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);  // still high: no edge
  EXPECT_EQ(b.drive.state(), Cia402State::kFault);
  ASSERT_EQ(b.write(0x6040, 0, 0x0F, 2), 0u);  // enable is ignored in fault
  EXPECT_EQ(b.drive.state(), Cia402State::kFault);
  b.take();
  ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);  // rising edge
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(b.read(0x603F, 0).value, 0);
  EXPECT_EQ(b.read(0x1001, 0).value, 0);
}

TEST(Cia402, FaultResetEdgeThroughRpdoAtSync) {
  DriveConfig c = bench_config();
  c.fault_reaction_ns = 0;
  Bench b(c);
  b.nmt(0x01, b.id());
  b.drive.inject_fault(0x5530, b.now, b.out);
  b.run_ms(1);
  ASSERT_EQ(b.drive.state(), Cia402State::kFault);
  b.rpdo1(0x80, 0);
  EXPECT_EQ(b.drive.state(), Cia402State::kFault) << "not before the SYNC";
  b.sync();
  EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
  b.rpdo1(0x80, 0);
  b.sync();
  b.rpdo1(0x06, 0);
  b.sync();
  EXPECT_EQ(b.drive.state(), Cia402State::kReadyToSwitchOn);
}

TEST(Cia402, EnablingWithAStaleZeroTargetJumpsToZero) {
  // The failure the design warns about: enable with target 0 while the axis stands elsewhere.
  DriveConfig c = bench_config();
  c.axis.initial_position_mm = 50.0;
  c.axis.mode_damping = 0.7;
  Bench b(c);
  EXPECT_EQ(b.drive.actual_position(), 50000);
  ASSERT_EQ(b.write(0x6065, 0, 0xFFFFFFFF, 4), 0u);  // supervision off for this test
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  b.nmt(0x01, b.id());
  b.rpdo1(0x06, 0);
  b.sync();
  b.rpdo1(0x07, 0);
  b.sync();
  b.rpdo1(0x0F, 0);
  b.sync();
  ASSERT_EQ(b.drive.state(), Cia402State::kOperationEnabled);
  b.sync();
  b.run_ms(500);
  EXPECT_NEAR(b.drive.actual_position(), 0, 5);
}

TEST(Cia402, NoModeChangeWhileHalted) {
  Bench b;
  b.enable_csp_by_sdo();
  ASSERT_EQ(b.write(0x6040, 0, 0x010F, 2), 0u);  // halt
  ASSERT_EQ(b.write(0x6060, 0, 0, 1), 0u);
  EXPECT_EQ(b.read(0x6061, 0).value, 8) << "the display keeps the old mode while halted";
  ASSERT_EQ(b.write(0x6040, 0, 0x000F, 2), 0u);  // release
  EXPECT_EQ(b.read(0x6061, 0).value, 0);
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  EXPECT_EQ(b.read(0x6061, 0).value, 8) << "not halted: at once";
}

TEST(Cia402, QuirkResetCommunicationNeededAfterHeartbeatLoss) {
  for (bool quirk : {false, true}) {
    DriveConfig c = bench_config();
    c.fault_reaction_ns = 0;
    c.reset_comm_needed_after_heartbeat_loss = quirk;
    Bench b(c);
    ASSERT_EQ(b.write(0x1016, 1, (1u << 16) | 20, 4), 0u);
    ASSERT_EQ(b.write(0x6007, 0, 1, 2), 0u);  // fault on loss
    b.enable_csp_by_sdo();
    b.receive(make_frame(0x701, {0x05}));
    b.run_ms(30);
    ASSERT_EQ(b.drive.state(), Cia402State::kFault) << "quirk " << quirk;
    ASSERT_EQ(b.write(0x6040, 0, 0x00, 2), 0u);
    ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);
    if (!quirk) {
      EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
      continue;
    }
    EXPECT_EQ(b.drive.state(), Cia402State::kFault) << "reset refused before reset comm";
    b.nmt(0x82, b.id());
    ASSERT_EQ(b.write(0x6040, 0, 0x00, 2), 0u);
    ASSERT_EQ(b.write(0x6040, 0, 0x80, 2), 0u);
    EXPECT_EQ(b.drive.state(), Cia402State::kSwitchOnDisabled);
  }
}

}  // namespace
}  // namespace gantry::sim::test
