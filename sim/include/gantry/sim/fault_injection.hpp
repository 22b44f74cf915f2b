#pragma once
// What gantry-sim can make a drive do wrong at run time (Drive::set_silent, set_slip, ...): read
// by the drive's communication (sim::Drive) and by its CiA 402 device side (sim::Cia402Device).

#include <cstdint>

namespace gantry::sim {

// Misbehaviour switched on at run time, per drive.
struct FaultInjection {
  bool silent = false;               // the drive sends nothing at all (it still listens)
  bool heartbeat_stopped = false;    // no heartbeat frames, everything else normal
  bool tpdo_dropped = false;         // TPDOs are sampled but not sent
  std::int64_t sdo_delay_ns = 0;     // every SDO reply is held back this long
  std::uint32_t sdo_abort_code = 0;  // non-zero: every SDO request is answered with this abort
  // Added to every position the drive reports and takes (0x6064, 0x607A): an encoder whose
  // reference moved, e.g. an incremental one back at 0 after a reboot. The axis does not move.
  std::int32_t position_offset = 0;
  // Slip: while the drive is in operation enabled its measured position (0x6064) drifts from
  // where its loop holds the axis at this rate, mm/s of the drive's own direction, as when a
  // belt or pinion of one end of a gantry beam slips and its encoder on the load side sees it.
  // What has drifted stays (the beam is racked) after the slip is switched off.
  double slip_mm_per_s = 0.0;
};

}  // namespace gantry::sim
