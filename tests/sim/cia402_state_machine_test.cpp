// The simulated drive's CiA 402 state machine as pure functions: every controlword decodes to
// exactly one device command, the transitions of the profile, and the statusword bits of each
// state (which the master's decoder must read back as that state).

#include "gantry/sim/cia402_state_machine.hpp"

#include <gtest/gtest.h>

namespace gantry::sim {
namespace {

using S = Cia402State;
using C = DeviceCommand;
namespace cw = canopen::controlword;

TEST(Cia402StateMachine, ControlwordsDecodeToTheProfilesCommands) {
  EXPECT_EQ(device_command(0x0000), C::kDisableVoltage);
  EXPECT_EQ(device_command(0x000D), C::kDisableVoltage);  // bit 1 clear decides
  EXPECT_EQ(device_command(cw::kQuickStop), C::kQuickStop);
  EXPECT_EQ(device_command(0x000B), C::kQuickStop);
  EXPECT_EQ(device_command(cw::kShutdown), C::kShutdown);
  EXPECT_EQ(device_command(0x000E), C::kShutdown);  // bit 3 does not matter without bit 0
  EXPECT_EQ(device_command(cw::kSwitchOn), C::kSwitchOn);
  EXPECT_EQ(device_command(cw::kEnableOperation), C::kEnableOperation);
  EXPECT_EQ(device_command(cw::kEnableOperation | cw::kHalt), C::kEnableOperation);
}

TEST(Cia402StateMachine, TransitionsOfTheProfile) {
  EXPECT_EQ(next_state(S::kSwitchOnDisabled, C::kShutdown, 2), S::kReadyToSwitchOn);  // 2
  EXPECT_EQ(next_state(S::kSwitchOnDisabled, C::kEnableOperation, 2), S::kSwitchOnDisabled);
  EXPECT_EQ(next_state(S::kReadyToSwitchOn, C::kSwitchOn, 2), S::kSwitchedOn);  // 3
  EXPECT_EQ(next_state(S::kReadyToSwitchOn, C::kEnableOperation, 2), S::kOperationEnabled);
  EXPECT_EQ(next_state(S::kSwitchedOn, C::kEnableOperation, 2), S::kOperationEnabled);       // 4
  EXPECT_EQ(next_state(S::kOperationEnabled, C::kSwitchOn, 2), S::kSwitchedOn);              // 5
  EXPECT_EQ(next_state(S::kSwitchedOn, C::kShutdown, 2), S::kReadyToSwitchOn);               // 6
  EXPECT_EQ(next_state(S::kReadyToSwitchOn, C::kQuickStop, 2), S::kSwitchOnDisabled);        // 7
  EXPECT_EQ(next_state(S::kOperationEnabled, C::kShutdown, 2), S::kReadyToSwitchOn);         // 8
  EXPECT_EQ(next_state(S::kOperationEnabled, C::kDisableVoltage, 2), S::kSwitchOnDisabled);  // 9
  EXPECT_EQ(next_state(S::kSwitchedOn, C::kDisableVoltage, 2), S::kSwitchOnDisabled);        // 10
  EXPECT_EQ(next_state(S::kOperationEnabled, C::kQuickStop, 2), S::kQuickStopActive);        // 11
  EXPECT_EQ(next_state(S::kQuickStopActive, C::kDisableVoltage, 2), S::kSwitchOnDisabled);   // 12
  EXPECT_EQ(next_state(S::kQuickStopActive, C::kEnableOperation, 2), S::kQuickStopActive);
  EXPECT_EQ(next_state(S::kQuickStopActive, C::kEnableOperation, 6), S::kOperationEnabled);  // 16
  EXPECT_EQ(next_state(S::kOperationEnabled, C::kEnableOperation, 2), S::kOperationEnabled);
}

TEST(Cia402StateMachine, NoCommandLeavesFaultFaultReactionOrNotReady) {
  for (const S s : {S::kFault, S::kFaultReactionActive, S::kNotReadyToSwitchOn}) {
    for (const C c :
         {C::kDisableVoltage, C::kQuickStop, C::kShutdown, C::kSwitchOn, C::kEnableOperation}) {
      EXPECT_EQ(next_state(s, c, 6), s);
    }
  }
}

TEST(Cia402StateMachine, TheMastersDecoderReadsEachStateBack) {
  for (const S s :
       {S::kNotReadyToSwitchOn, S::kSwitchOnDisabled, S::kReadyToSwitchOn, S::kSwitchedOn,
        S::kOperationEnabled, S::kQuickStopActive, S::kFaultReactionActive, S::kFault}) {
    EXPECT_EQ(canopen::decode_statusword(state_bits(s)), s);
  }
}

}  // namespace
}  // namespace gantry::sim
