#pragma once
// gantryctl identify: the lightly damped mode of one axis from a job trace (docs/trace.md): the
// drive's actual positions once the setpoints rest, fitted as a damped oscillation
// (mode_fit.hpp); prints the --suppress-mode values and the configuration lines
// (docs/vibration.md, "Identifying the mode").

#include <ostream>
#include <string>
#include <string_view>

#include "gantry/result.hpp"
#include "mode_fit.hpp"

namespace gantry::cli {

// Where the fit window of a trace lies and what it found.
struct TraceModeFit {
  ModeFit mode;
  double window_start_s = 0.0;  // trace time of its first sample
  double window_s = 0.0;
  int filled = 0;  // rows without an actual position, left out of the fit
  // Fitted against the loop's wake-up times (t_woke); else (an older trace) SYNCs x period.
  bool timed = false;
};

// The fit on the trace CSV `csv` (gantryctl trace's format) for axis `axis` (its column
// prefix): the rows from `skip_s` after the trace's last setpoint that ends a job or a stop ramp
// to the end.
Result<TraceModeFit> identify_from_trace_csv(std::string_view csv, const std::string& source,
                                             const std::string& axis, double skip_s,
                                             const ModeFitOptions& options);

int run_identify(int argc, char** argv, int first, std::ostream& out, std::ostream& err);

}  // namespace gantry::cli
