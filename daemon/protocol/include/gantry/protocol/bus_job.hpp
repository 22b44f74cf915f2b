#pragma once
// A job as the protocol carries it: a PlanRequest plus the id that names it on the bus and
// whether it starts by itself once planned.

#include <cstdint>

#include "gantry/planner.hpp"

namespace gantry::daemon::protocol {

struct BusJob {
  std::uint8_t id = 0;
  bool start_when_planned = false;
  PlanRequest request;
};

}  // namespace gantry::daemon::protocol
