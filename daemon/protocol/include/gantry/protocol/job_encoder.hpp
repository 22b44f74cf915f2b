#pragma once
// Job -> the frames that submit it (BEGIN, LIMIT..., CYCLE_JERK..., POINT..., COMMIT), as gantryctl
// sends a job file. Refuses what the wire format cannot carry instead of silently changing it:
// fixed durations, non-rest boundary states, asymmetric limits, positions off the 1 um grid.

#include <cstdint>
#include <vector>

#include "gantry/can/frame.hpp"
#include "gantry/job_file.hpp"
#include "gantry/result.hpp"

namespace gantry::daemon::protocol {

struct EncodeOptions {
  std::uint8_t job_id = 1;  // 1..255
  bool start_when_planned = false;
  std::uint32_t command_id = 0x680;  // ProtocolIds::command()
  // The machine's axis count: a job with another is refused (the frames do not say how many
  // axes a via point has). 0: any (1..kMaxAxes), for a sender that does not know the machine.
  int axes = 3;
};

Result<std::vector<can::Frame>> encode_job(const Job& job, const EncodeOptions& options);

}  // namespace gantry::daemon::protocol
