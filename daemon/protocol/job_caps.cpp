#include "gantry/protocol/job_caps.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace gantry::daemon::protocol {

namespace {

std::uint16_t clamp_index(double v) {
  if (!(v > 0.0)) return 0;
  return static_cast<std::uint16_t>(std::min(65535.0, std::floor(v)));
}

std::string seconds(double s) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

}  // namespace

long job_segments(long via_points, long repetitions) {
  if (via_points < 2 || repetitions < 1) return 0;
  return (via_points - 1) * repetitions;
}

double shortest_duration(const PlanRequest& r) {
  const auto points = r.via_points.rows();
  const auto axes = r.via_points.cols();
  if (points < 2 || static_cast<long>(r.limits.axes.size()) != axes) return 0.0;
  double cycle = 0.0;
  for (Eigen::Index i = 0; i + 1 < points; ++i) {
    double segment = 0.0;
    for (Eigen::Index a = 0; a < axes; ++a) {
      const double d = r.via_points(i + 1, a) - r.via_points(i, a);
      const AxisLimits& l = r.limits.axes[static_cast<std::size_t>(a)];
      const double v = d >= 0.0 ? l.v_max : -l.v_min;
      if (!(v > 0.0) || !std::isfinite(v) || !std::isfinite(d)) return 0.0;
      segment = std::max(segment, std::fabs(d) / v);
    }
    cycle += segment;
  }
  return cycle * std::max(1, r.repetitions);
}

std::optional<CapViolation> check_job_caps(long via_points, long repetitions, const JobCaps& caps) {
  if (via_points > caps.max_points) {
    return CapViolation{
        ProtocolError::kTooManyPoints, clamp_index(caps.max_points),
        "the job has " + std::to_string(via_points) +
            " via points, more than max_job_points = " + std::to_string(caps.max_points)};
  }
  const long segments = job_segments(via_points, repetitions);
  if (segments > caps.max_segments) {
    const long per_cycle = std::max(1L, via_points - 1);
    return CapViolation{
        ProtocolError::kTooManySegments,
        clamp_index(static_cast<double>(caps.max_segments / per_cycle)),
        "the job has " + std::to_string(segments) + " segments (" + std::to_string(per_cycle) +
            " per cycle x " + std::to_string(repetitions) +
            " repetitions), more than max_job_segments = " + std::to_string(caps.max_segments) +
            " (at most " + std::to_string(caps.max_segments / per_cycle) +
            " repetitions of this cycle)"};
  }
  return std::nullopt;
}

std::optional<CapViolation> check_job_caps(const PlanRequest& r, const JobCaps& caps) {
  if (auto v = check_job_caps(static_cast<long>(r.via_points.rows()), r.repetitions, caps)) {
    return v;
  }
  const double shortest = shortest_duration(r);
  if (shortest > caps.max_duration_s) {
    const double per_cycle = shortest / std::max(1, r.repetitions);
    return CapViolation{ProtocolError::kJobTooLong, clamp_index(caps.max_duration_s / per_cycle),
                        "the job takes at least " + seconds(shortest) +
                            " (every segment at the velocity limit), more than "
                            "max_job_duration_s = " +
                            seconds(caps.max_duration_s)};
  }
  return std::nullopt;
}

std::optional<CapViolation> check_planned_duration(double duration_s, const JobCaps& caps) {
  if (!(duration_s > caps.max_duration_s)) return std::nullopt;
  return CapViolation{ProtocolError::kJobTooLong, 0,
                      "the planned job takes " + seconds(duration_s) +
                          ", more than max_job_duration_s = " + seconds(caps.max_duration_s)};
}

}  // namespace gantry::daemon::protocol
