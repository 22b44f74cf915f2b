#pragma once
// gantryctl trace: fetches the job trace from gantryd's control socket (docs/trace.md), writes
// it as CSV (one row per cycle: commanded p, v, a, j, target, actual and following error per
// axis) and plots it with scripts/plot_run.py.

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "control_client.hpp"
#include "gantry/protocol/trace_message.hpp"
#include "gantry/result.hpp"

namespace gantry::cli {

struct FetchedTrace {
  daemon::protocol::TraceHeader header;
  std::vector<daemon::protocol::TraceRow> rows;
};

// Asks for the trace and reads it to its end. `pump` runs between two reads (the test's
// housekeeping pass; gantryctl sleeps a millisecond); gives up after `timeout_s` without a
// message.
Result<FetchedTrace> fetch_trace(ControlClient& client, double timeout_s,
                                 const std::function<void()>& pump);

// The CSV of docs/trace.md: comment lines ('#') saying what the trace holds (and when it is
// cut short), a header line, one line per cycle.
void write_trace_csv(const FetchedTrace& trace, std::ostream& out);

// The trace from the control socket at `path`, as gantryctl's commands fetch it (a millisecond's
// sleep between reads). On failure, `err` gets "gantryctl <command>: " and the reason, and
// *exit_code the exit code: usage (no socket), timeout or refused (no trace).
std::optional<FetchedTrace> fetch_trace_from(const std::string& path, double timeout_s,
                                             const char* command, std::ostream& err,
                                             int* exit_code);

int run_trace(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace gantry::cli
