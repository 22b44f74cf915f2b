#pragma once
// Stable short names of bus events, for logs and status output.

#include "gantry/can/bus.hpp"

namespace gantry::can {

constexpr const char* to_string(BusEventKind kind) {
  switch (kind) {
    case BusEventKind::kBusOff:
      return "bus_off";
    case BusEventKind::kErrorPassive:
      return "error_passive";
    case BusEventKind::kErrorWarning:
      return "error_warning";
    case BusEventKind::kControllerProblem:
      return "controller_problem";
    case BusEventKind::kRestarted:
      return "restarted";
    case BusEventKind::kTxTimeout:
      return "tx_timeout";
    case BusEventKind::kOther:
      return "other";
    case BusEventKind::kErrorActive:
      return "error_active";
  }
  return "other";
}

}  // namespace gantry::can
