#pragma once
// The CiA 402 device state machine of a simulated drive as pure functions: what a controlword
// commands, which state it leads to, and the statusword bits of each state. Written out from the
// profile, not taken from the master's decoder (drivers/canopen/cia402.hpp): the simulator is an
// independent check of it, with the same names. What entering a state does to the axis (brake,
// stop ramp, CSP start) stays with the drive (sim::Drive).

#include <cstdint>

#include "gantry/canopen/cia402.hpp"

namespace gantry::sim {

using canopen::Cia402State;

// The device control commands of CiA 402, from controlword bits 0..3 (bit 7, fault reset, is an
// edge and the drive's to watch). Every controlword is exactly one of them.
enum class DeviceCommand : std::uint8_t {
  kDisableVoltage,   // bit 1 clear
  kQuickStop,        // bit 1 set, bit 2 clear
  kShutdown,         // bits 1, 2 set, bit 0 clear
  kSwitchOn,         // bits 0..2 set, bit 3 clear
  kEnableOperation,  // bits 0..3 set
};
DeviceCommand device_command(std::uint16_t controlword);

// The state `command` leads to from `state` (transitions 2..12 and 16 of CiA 402; `state` again
// where it commands nothing). From operation enabled a quick stop leads to quick stop active
// (the drive decides by 0x605A whether it ramps or goes straight to switch on disabled); from
// quick stop active, enable operation returns to operation enabled for quick stop options 5..8.
// Not ready to switch on, fault reaction active and fault take no command.
Cia402State next_state(Cia402State state, DeviceCommand command, std::int64_t quick_stop_option);

// Statusword bits 0..3, 5 and 6 of a state.
std::uint16_t state_bits(Cia402State state);

}  // namespace gantry::sim
