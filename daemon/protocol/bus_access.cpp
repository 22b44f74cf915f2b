#include "gantry/protocol/bus_access.hpp"

namespace gantry::daemon::protocol {

namespace {
constexpr const char* kNames[kBusCommands] = {"job",   "start",  "stop", "abort",
                                              "reset", "status", "power"};
}

const char* to_string(BusCommand c) { return kNames[static_cast<int>(c)]; }

std::optional<BusCommand> parse_bus_command(std::string_view name) {
  for (int i = 0; i < kBusCommands; ++i) {
    if (name == kNames[i]) return static_cast<BusCommand>(i);
  }
  return std::nullopt;
}

BusCommand bus_command_of(const Command& c) {
  if (is_job_frame(c)) return BusCommand::kJob;
  // HOME sets the axes moving as START does: the allow list's "start" covers both. HOLD only
  // brings motion to rest, like STOP; RESUME and OVERRIDE set the axes moving (faster), like START.
  if (std::holds_alternative<Start>(c) || std::holds_alternative<Home>(c)) {
    return BusCommand::kStart;
  }
  if (std::holds_alternative<Stop>(c) || std::holds_alternative<Hold>(c)) return BusCommand::kStop;
  if (std::holds_alternative<Resume>(c) || std::holds_alternative<Override>(c)) {
    return BusCommand::kStart;
  }
  // JOG sets an axis moving like START; a JOG of velocity 0 only brings it to rest, like STOP.
  if (const auto* j = std::get_if<Jog>(&c)) {
    return j->velocity == 0 ? BusCommand::kStop : BusCommand::kStart;
  }
  if (std::holds_alternative<Abort>(c)) return BusCommand::kAbort;
  if (std::holds_alternative<Reset>(c)) return BusCommand::kReset;
  if (std::holds_alternative<Power>(c)) return BusCommand::kPower;
  return BusCommand::kStatus;
}

bool BusAccess::allows(BusCommand c) const {
  if (c == BusCommand::kStop || c == BusCommand::kStatus) return true;
  if (!jobs && (c == BusCommand::kJob || c == BusCommand::kStart || c == BusCommand::kReset ||
                c == BusCommand::kPower)) {
    return false;
  }
  return listed[static_cast<int>(c)];
}

std::optional<Rejection> check_bus_access(const Command& c, const BusAccess& access) {
  const BusCommand kind = bus_command_of(c);
  if (access.allows(kind)) return std::nullopt;
  const bool by_bus_jobs = !access.jobs && access.listed[static_cast<int>(kind)];
  return Rejection{job_of(c), command_byte(c),
                   by_bus_jobs ? ProtocolError::kBusJobsDisabled : ProtocolError::kNotAllowed, 0,
                   0};
}

}  // namespace gantry::daemon::protocol
