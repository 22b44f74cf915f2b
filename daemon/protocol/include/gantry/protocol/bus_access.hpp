#pragma once
// Which commands the daemon takes from the CAN bus. Any node on the bus, and any local process
// (CAN_RAW needs no privilege), can send a frame, and a frame carries no sender: so what the bus
// may do is a configuration choice ([access] bus_commands, [protocol] bus_jobs), and everything
// else goes through the local control socket, whose peers are checked (docs/security.md). STOP
// and STATUS_REQUEST are always taken: stopping the machine and asking how it is must work from
// anywhere.

#include <array>
#include <optional>
#include <string>
#include <string_view>

#include "gantry/protocol/command.hpp"
#include "gantry/protocol/rejection.hpp"

namespace gantry::daemon::protocol {

// The commands as the allow list names them; "job" is BEGIN, POINT, LIMIT, CYCLE_JERK and COMMIT.
enum class BusCommand { kJob, kStart, kStop, kAbort, kReset, kStatus, kPower };
inline constexpr int kBusCommands = 7;

const char* to_string(BusCommand c);
std::optional<BusCommand> parse_bus_command(std::string_view name);
BusCommand bus_command_of(const Command& c);

struct BusAccess {
  // What [access] bus_commands lists (every command by default).
  std::array<bool, kBusCommands> listed{true, true, true, true, true, true, true};
  // [protocol] bus_jobs = false: no jobs, START, POWER or RESET from the bus, whatever is listed.
  bool jobs = true;
  bool allows(BusCommand c) const;
};

// Nothing when `c` may come from the bus, else the refusal: bus_jobs_disabled when bus_jobs
// turns it off, not_allowed when the list leaves it out (field 0: the command byte).
std::optional<Rejection> check_bus_access(const Command& c, const BusAccess& access);

}  // namespace gantry::daemon::protocol
