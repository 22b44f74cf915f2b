#pragma once
// The job file (TOML), the one way to give a job everything the command line cannot: per-axis and
// asymmetric limits, boundary states, cycles. Format: docs/job-file.md. Every error names the
// file, the line and the key; unknown keys are errors too, so a typo never passes unnoticed.

#include <string>
#include <string_view>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/result.hpp"

namespace gantry {

struct Job {
  std::string name;
  PlanRequest request;            // method, via points, boundary, limits, options, cycles
  std::vector<double> durations;  // fixed timing instead of time-optimal, when given
  bool has_limits = false;
  bool has_jerk_ramp = false;        // [options] jerk_ramp given (else the caller's default stands)
  bool has_windowing = false;        // [options] windowed given (likewise)
  bool has_windowed_budget = false;  // [options] windowed_budget given (likewise)
};

Result<Job> parse_job_file(std::string_view text, const std::string& source);

}  // namespace gantry
