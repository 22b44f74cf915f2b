// The job file parser must turn any bytes into a job or an error, never crash or hang, and a
// job it accepts must be one the planner's validation accepts or refuses cleanly.
#include <cstdint>
#include <string_view>

#include "gantry/interpolation.hpp"
#include "gantry/job_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto job = gantry::parse_job_file(text, "fuzz.toml");
  if (job && job.value().request.via_points.rows() < 64 && !job.value().durations.empty()) {
    // Durations given: the interpolation validates and, if valid, solves; both must be safe.
    gantry::InterpolationInput in{job.value().request.method, job.value().request.via_points,
                                  job.value().durations, job.value().request.start,
                                  job.value().request.end};
    (void)gantry::interpolate(in);
  }
  return 0;
}
