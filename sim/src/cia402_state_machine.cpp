#include "gantry/sim/cia402_state_machine.hpp"

namespace gantry::sim {

namespace {
namespace cw = canopen::controlword;
namespace sw = canopen::statusword;
using S = Cia402State;
using C = DeviceCommand;
}  // namespace

DeviceCommand device_command(std::uint16_t controlword) {
  if ((controlword & cw::kBitEnableVoltage) == 0) return C::kDisableVoltage;
  if ((controlword & cw::kBitQuickStop) == 0) return C::kQuickStop;
  if ((controlword & cw::kBitSwitchOn) == 0) return C::kShutdown;
  if ((controlword & cw::kCommandBits) != cw::kEnableOperation) return C::kSwitchOn;
  return C::kEnableOperation;
}

Cia402State next_state(Cia402State state, DeviceCommand command, std::int64_t quick_stop_option) {
  switch (state) {
    case S::kSwitchOnDisabled:
      return command == C::kShutdown ? S::kReadyToSwitchOn : state;
    case S::kReadyToSwitchOn:
      switch (command) {
        case C::kSwitchOn:
          return S::kSwitchedOn;
        case C::kEnableOperation:
          return S::kOperationEnabled;  // transitions 3 and 4 at once, as most drives do
        case C::kDisableVoltage:
        case C::kQuickStop:
          return S::kSwitchOnDisabled;
        case C::kShutdown:
          return state;
      }
      return state;
    case S::kSwitchedOn:
      switch (command) {
        case C::kEnableOperation:
          return S::kOperationEnabled;
        case C::kShutdown:
          return S::kReadyToSwitchOn;
        case C::kDisableVoltage:
        case C::kQuickStop:
          return S::kSwitchOnDisabled;
        case C::kSwitchOn:
          return state;
      }
      return state;
    case S::kOperationEnabled:
      switch (command) {
        case C::kSwitchOn:
          return S::kSwitchedOn;
        case C::kShutdown:
          return S::kReadyToSwitchOn;
        case C::kDisableVoltage:
          return S::kSwitchOnDisabled;
        case C::kQuickStop:
          return S::kQuickStopActive;
        case C::kEnableOperation:
          return state;
      }
      return state;
    case S::kQuickStopActive:
      if (command == C::kDisableVoltage) return S::kSwitchOnDisabled;
      if (command == C::kEnableOperation && quick_stop_option >= 5) return S::kOperationEnabled;
      return state;
    case S::kUnknown:
    case S::kNotReadyToSwitchOn:
    case S::kFaultReactionActive:
    case S::kFault:
      return state;
  }
  return state;
}

std::uint16_t state_bits(Cia402State state) {
  switch (state) {
    case S::kUnknown:  // never the drive's own state
    case S::kNotReadyToSwitchOn:
      return 0;
    case S::kSwitchOnDisabled:
      return sw::kSwitchOnDisabled;
    case S::kReadyToSwitchOn:
      return sw::kReadyToSwitchOn | sw::kVoltageEnabled | sw::kQuickStop;
    case S::kSwitchedOn:
      return sw::kReadyToSwitchOn | sw::kSwitchedOn | sw::kVoltageEnabled | sw::kQuickStop;
    case S::kOperationEnabled:
      return sw::kReadyToSwitchOn | sw::kSwitchedOn | sw::kOperationEnabled | sw::kVoltageEnabled |
             sw::kQuickStop;
    case S::kQuickStopActive:
      return sw::kReadyToSwitchOn | sw::kSwitchedOn | sw::kOperationEnabled | sw::kVoltageEnabled;
    case S::kFaultReactionActive:
      return sw::kReadyToSwitchOn | sw::kSwitchedOn | sw::kOperationEnabled | sw::kFault |
             sw::kVoltageEnabled;
    case S::kFault:
      return sw::kFault;
  }
  return 0;
}

}  // namespace gantry::sim
