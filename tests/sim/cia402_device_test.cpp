// The device side of CiA 402 alone (sim::Cia402Device), without the drive's bus side: stored
// controlwords and modes go in as Drive::store hands them over, the sub-steps run on a hand-held
// clock, and the EMCY codes the device asks for are collected. The whole drive is tested through
// its frames in cia402_test.cpp, supervision_test.cpp and homing_test.cpp.

#include "gantry/sim/cia402_device.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "gantry/canopen/cia301.hpp"

namespace gantry::sim {
namespace {

namespace od = canopen::od;
namespace cw = canopen::controlword;
namespace sw = canopen::statusword;
namespace er = canopen::error_register;
namespace emcy = canopen::emcy;
using S = Cia402State;

constexpr std::int64_t kMs = 1'000'000;

struct EmcyLog final : Cia402Device::Emcy {
  std::vector<std::uint16_t> codes;
  void send_emcy(std::uint16_t code, can::FrameSink&) override { codes.push_back(code); }
};

struct NullSink final : can::FrameSink {
  void push(const can::Frame&) override {}
};

// One device on its dictionary and axis (1000 counts/mm, 0.1 ms sub-steps), booted at t = 0.
struct Rig {
  explicit Rig(const Cia402DeviceConfig& config = {})
      : device(config, od, axis, homing, faults, emcy) {
    // The error register is the communication profile's; the drive adds it, the device sets it.
    od.add(od::kErrorRegister, 0, DataType::kU8, Access::kReadOnly, 0, 0, 0xFF, kTpdo,
           "error register");
    Cia402Device::add_objects(od);
    device.boot(now);
    device.update_feedback();
  }

  // As Drive::store: the value stored first, then what it means to the device.
  void controlword(std::uint16_t value) {
    od.set(od::kControlword, 0, value);
    device.on_controlword(value, now, out);
    device.update_feedback();
  }
  void mode(std::int8_t value) {
    od.set(od::kModesOfOperation, 0, value);
    device.on_mode_written(value, now);
    device.update_feedback();
  }
  void target_at_sync(std::int32_t counts) {
    od.set(od::kTargetPosition, 0, counts);
    device.on_sync(now);
    device.update_feedback();
  }
  void run_ns(std::int64_t ns) {
    const std::int64_t end = now + ns;
    while (now + axis.params().substep_ns <= end) {
      now += axis.params().substep_ns;
      device.step(now, out);
    }
  }
  void enable(std::int8_t in_mode) {
    mode(in_mode);
    controlword(cw::kShutdown);
    controlword(cw::kEnableOperation);
  }
  std::uint16_t statusword() const {
    return static_cast<std::uint16_t>(od.get(od::kStatusword, 0));
  }

  ObjectDictionary od;
  AxisModel axis{AxisParams{}};
  HomingMotion homing;
  FaultInjection faults;
  EmcyLog emcy;
  NullSink out;
  std::int64_t now = 0;
  Cia402Device device;
};

TEST(Cia402Device, BootsIntoSwitchOnDisabledAndFollowsOnceEnabledInCsp) {
  Rig r;
  EXPECT_EQ(r.device.state(), S::kSwitchOnDisabled);
  EXPECT_TRUE(r.statusword() & sw::kSwitchOnDisabled);
  EXPECT_FALSE(r.device.following());

  r.enable(canopen::kModeCyclicSynchronousPosition);
  EXPECT_EQ(r.device.state(), S::kOperationEnabled);
  EXPECT_EQ(r.od.get(od::kModesDisplay, 0), canopen::kModeCyclicSynchronousPosition);
  EXPECT_TRUE(r.device.following());
  // The feedback objects are the device's: 0x6041 is what statusword() says.
  EXPECT_EQ(r.statusword(), r.device.statusword());
  EXPECT_TRUE(r.statusword() & sw::kFollowsTarget);
  EXPECT_TRUE(r.statusword() & sw::kOperationEnabled);
  EXPECT_TRUE(r.emcy.codes.empty());
}

TEST(Cia402Device, CspMovesTheDemandToTheTargetOverTheInterpolationPeriod) {
  Rig r;
  r.enable(canopen::kModeCyclicSynchronousPosition);
  r.run_ns(2 * kMs);
  EXPECT_EQ(r.axis.demand(), 0.0);  // no SYNC yet: the demand stays where the axis stood

  r.target_at_sync(1000);  // 1 mm, 0x60C2 = 1 ms
  r.run_ns(kMs / 2);
  EXPECT_NEAR(r.axis.demand(), 0.5, 1e-9);
  r.run_ns(kMs);
  EXPECT_DOUBLE_EQ(r.axis.demand(), 1.0);  // and held at the target after the period
}

TEST(Cia402Device, AModeWrittenWhileHaltedWaitsForTheRelease) {
  Rig r;
  r.enable(canopen::kModeCyclicSynchronousPosition);
  r.controlword(cw::kEnableOperation | cw::kHalt);
  EXPECT_FALSE(r.device.following());
  r.mode(canopen::kModeHoming);
  EXPECT_EQ(r.od.get(od::kModesDisplay, 0), canopen::kModeCyclicSynchronousPosition);
  EXPECT_FALSE(r.device.homing_mode());

  r.controlword(cw::kEnableOperation);
  EXPECT_EQ(r.od.get(od::kModesDisplay, 0), canopen::kModeHoming);
  EXPECT_TRUE(r.device.homing_mode());
}

TEST(Cia402Device, FollowingErrorFaultsAfterItsTimeoutAndAFaultResetClearsIt) {
  Rig r;
  r.od.set(od::kFollowingErrorWindow, 0, 10);  // counts
  r.od.set(od::kFollowingErrorTimeout, 0, 2);  // ms
  r.enable(canopen::kModeCyclicSynchronousPosition);
  r.target_at_sync(100'000);  // 100 mm in one period: far more than the loop can follow

  // Outside the window from the first sub-step (0.1 ms); the fault comes once the timeout is
  // exceeded, at 2.2 ms.
  r.run_ns(2 * kMs + kMs / 10);
  EXPECT_EQ(r.device.state(), S::kOperationEnabled);
  EXPECT_TRUE(r.statusword() & sw::kFollowingError);
  EXPECT_TRUE(r.emcy.codes.empty());
  r.run_ns(kMs / 10);
  EXPECT_EQ(r.device.state(), S::kFaultReactionActive);
  ASSERT_EQ(r.emcy.codes, std::vector<std::uint16_t>{emcy::kFollowingError});
  EXPECT_EQ(r.od.get(od::kErrorCode, 0), emcy::kFollowingError);
  EXPECT_EQ(r.od.get(od::kErrorRegister, 0), er::kGeneric | er::kDeviceProfile);
  EXPECT_TRUE(r.axis.ramping());  // it was moving: the fault reaction ramps it to a stop

  r.run_ns(kMs);  // fault_reaction_ns
  EXPECT_EQ(r.device.state(), S::kFault);
  EXPECT_TRUE(r.statusword() & sw::kFault);

  r.controlword(cw::kFaultReset);
  EXPECT_EQ(r.device.state(), S::kSwitchOnDisabled);
  EXPECT_EQ(r.emcy.codes.back(), emcy::kNoError);
  EXPECT_EQ(r.od.get(od::kErrorCode, 0), 0);
  EXPECT_EQ(r.od.get(od::kErrorRegister, 0), 0);
}

TEST(Cia402Device, AfterALostMasterTheQuirkWantsAResetCommunicationBeforeAFaultReset) {
  Cia402DeviceConfig config;
  config.reset_comm_needed_after_heartbeat_loss = true;
  Rig r(config);
  r.enable(canopen::kModeCyclicSynchronousPosition);
  r.device.on_master_lost(r.now, r.out);  // 0x6007 = 1: a fault
  EXPECT_EQ(r.device.state(), S::kFaultReactionActive);
  ASSERT_EQ(r.emcy.codes, std::vector<std::uint16_t>{emcy::kHeartbeat});
  EXPECT_EQ(r.od.get(od::kErrorRegister, 0), er::kGeneric | er::kCommunication);
  r.run_ns(kMs);
  ASSERT_EQ(r.device.state(), S::kFault);

  r.controlword(cw::kFaultReset);
  EXPECT_EQ(r.device.state(), S::kFault);  // ignored
  r.controlword(0);
  r.device.reset_communication();
  r.controlword(cw::kFaultReset);
  EXPECT_EQ(r.device.state(), S::kSwitchOnDisabled);
}

TEST(Cia402Device, ALostMasterWithQuickStopOptionRampsThenDisables) {
  Rig r;
  r.od.set(od::kAbortConnectionOption, 0, 3);  // quick stop
  r.enable(canopen::kModeCyclicSynchronousPosition);
  r.target_at_sync(20);
  r.run_ns(kMs / 2);  // moving
  r.device.on_master_lost(r.now, r.out);
  EXPECT_EQ(r.device.state(), S::kQuickStopActive);
  EXPECT_TRUE(r.axis.ramping());
  ASSERT_EQ(r.emcy.codes, std::vector<std::uint16_t>{emcy::kHeartbeat});
  EXPECT_EQ(r.od.get(od::kErrorCode, 0), 0);  // reported, not a fault

  r.run_ns(200 * kMs);
  EXPECT_EQ(r.device.state(), S::kSwitchOnDisabled);
  EXPECT_TRUE(r.axis.at_rest());
}

TEST(Cia402Device, HomingOnTheCurrentPositionRedefinesItAtOnce) {
  Rig r;
  r.od.set(od::kHomingMethod, 0, 35);
  r.od.set(od::kHomeOffset, 0, 500);
  r.enable(canopen::kModeHoming);
  ASSERT_TRUE(r.device.homing_mode());
  EXPECT_EQ(r.od.get(od::kPositionActual, 0), 0);

  r.controlword(cw::kEnableOperation | cw::kHomingStart);
  EXPECT_EQ(r.homing.status(), HomingStatus::kAttained);
  EXPECT_EQ(r.device.home_shift_counts(), 500);
  EXPECT_EQ(r.od.get(od::kPositionActual, 0), 500);  // the home position reads as 0x607C
  EXPECT_TRUE(r.statusword() & sw::kHomingAttained);
  EXPECT_TRUE(r.statusword() & sw::kTargetReached);
  EXPECT_FALSE(r.statusword() & sw::kHomingError);
}

TEST(Cia402Device, WriteRulesOfItsObjects) {
  Rig r;
  auto rule = [&r](std::uint16_t index, std::int64_t value) {
    return r.device.validate_write(*r.od.find(index, 0), value);
  };
  EXPECT_EQ(rule(od::kModesOfOperation, canopen::kModeCyclicSynchronousPosition), 0u);
  EXPECT_EQ(rule(od::kModesOfOperation, canopen::kModeHoming), 0u);
  EXPECT_EQ(rule(od::kModesOfOperation, 1), sdo_abort::kValueRange);  // profile position: no
  EXPECT_EQ(rule(od::kQuickStopOption, 4), sdo_abort::kValueRange);
  EXPECT_EQ(rule(od::kQuickStopOption, 6), 0u);
  EXPECT_EQ(rule(od::kHomingMethod, 35), 0u);
  EXPECT_EQ(rule(od::kHomingMethod, 7), sdo_abort::kValueRange);
  EXPECT_EQ(rule(od::kControlword, 0xFFFF), 0u);  // no rule of its own

  // While homing, the homing objects are locked.
  r.od.set(od::kHomingMethod, 0, 19);
  r.enable(canopen::kModeHoming);
  r.controlword(cw::kEnableOperation | cw::kHomingStart);
  ASSERT_EQ(r.homing.status(), HomingStatus::kInProgress);
  EXPECT_EQ(rule(od::kHomeOffset, 10), sdo_abort::kWrongDeviceState);
  EXPECT_EQ(rule(od::kHomingMethod, 35), sdo_abort::kWrongDeviceState);
}

}  // namespace
}  // namespace gantry::sim
