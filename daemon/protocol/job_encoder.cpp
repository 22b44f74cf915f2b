#include "gantry/protocol/job_encoder.hpp"

#include <cmath>
#include <cstdio>

#include "gantry/interpolation.hpp"
#include "gantry/protocol/checksum.hpp"
#include "gantry/protocol/command.hpp"
#include "gantry/protocol/units.hpp"

namespace gantry::daemon::protocol {

namespace {
Error refuse(const std::string& what) { return Error{gantry::ErrorCode::kBadInput, what}; }

bool all_zero(const std::vector<double>& v) {
  for (double x : v) {
    if (x != 0.0) return false;
  }
  return true;
}
}  // namespace

Result<std::vector<can::Frame>> encode_job(const Job& job, const EncodeOptions& o) {
  const PlanRequest& r = job.request;
  if (o.job_id == 0) return refuse("job id 0 is reserved");
  const int axes = static_cast<int>(r.via_points.cols());
  if (axes < 1 || axes > kMaxAxes) {
    return refuse("the job protocol carries 1.." + std::to_string(kMaxAxes) +
                  " axes, the job has " + std::to_string(axes));
  }
  if (o.axes != 0 && axes != o.axes) {
    return refuse("the machine has " + std::to_string(o.axes) + " axes, the job has " +
                  std::to_string(axes));
  }
  if (r.via_points.rows() < 1 || r.via_points.rows() > 0xFFFF) {
    return refuse("the job protocol carries 1..65535 via points");
  }
  if (!job.durations.empty()) return refuse("fixed segment durations cannot be sent over the bus");
  if (!r.options.suppress_modes.empty()) {
    return refuse(
        "vibration modes ([[modes]]) cannot be sent over the bus: the daemon times a bus job "
        "against the modes of its own configuration ([axes.<name>] modes, "
        "docs/configuration.md); put them there, or run the file with gantryd --job");
  }
  for (const BoundaryState* b : {&r.start, &r.end}) {
    if (!all_zero(b->velocity) || !all_zero(b->acceleration) || !all_zero(b->jerk)) {
      return refuse("the bus carries jobs that start and end at rest only");
    }
  }
  if (!all_zero(r.cycle_velocity) || !all_zero(r.cycle_acceleration)) {
    return refuse("cycle boundary velocity / acceleration cannot be sent over the bus");
  }
  if (r.repetitions < 1 || r.repetitions > 0xFFFF) return refuse("repetitions must be 1..65535");
  if (r.repetitions == 1 && !all_zero(r.cycle_jerk)) {
    return refuse("cycle jerk needs repetitions > 1");
  }

  std::vector<can::Frame> frames;
  Begin b;
  b.job = o.job_id;
  b.method = r.method;
  b.flags = o.start_when_planned ? kFlagStartWhenPlanned : 0;
  b.points = static_cast<std::uint16_t>(r.via_points.rows());
  b.repetitions = static_cast<std::uint16_t>(r.repetitions);
  frames.push_back(encode_command(b, o.command_id));

  if (job.has_limits) {
    if (static_cast<int>(r.limits.axes.size()) != axes) {
      return refuse("limits need " + std::to_string(axes) + " axes");
    }
    for (int a = 0; a < axes; ++a) {
      const AxisLimits& l = r.limits.axes[a];
      const double lo[] = {l.v_min, l.a_min, l.j_min};
      const double hi[] = {l.v_max, l.a_max, l.j_max};
      static const char* kNames[] = {"velocity", "acceleration", "jerk"};
      for (int q = 0; q < 3; ++q) {
        // NaN compares unequal to everything: name it, not "asymmetric".
        if (!std::isfinite(lo[q]) || !std::isfinite(hi[q])) {
          char buf[96];
          std::snprintf(buf, sizeof buf, "%s limit [%g, %g] is not finite", kNames[q], lo[q],
                        hi[q]);
          return refuse(axis_name(a) + ": " + buf);
        }
        if (lo[q] != -hi[q]) {
          return refuse(axis_name(a) + ": asymmetric limits cannot be sent over the bus");
        }
        auto v = limit_from_si(hi[q]);
        if (!v || *v == 0) {
          return refuse(axis_name(a) + ": limit " + std::to_string(hi[q]) +
                        " is not a positive multiple of 0.01");
        }
        frames.push_back(encode_command(
            Limit{o.job_id, static_cast<std::uint8_t>(a), static_cast<Quantity>(q), *v},
            o.command_id));
      }
    }
  }
  if (r.repetitions > 1) {
    for (std::size_t a = 0; a < r.cycle_jerk.size(); ++a) {
      if (r.cycle_jerk[a] == 0.0) continue;  // 0 is the default: no frame needed
      auto v = jerk_from_si(r.cycle_jerk[a]);
      if (!v) return refuse("cycle jerk " + std::to_string(r.cycle_jerk[a]) + " is off the grid");
      frames.push_back(
          encode_command(CycleJerk{o.job_id, static_cast<std::uint8_t>(a), *v}, o.command_id));
    }
  }
  for (int i = 0; i < r.via_points.rows(); ++i) {
    for (int a = 0; a < axes; ++a) {
      auto um = position_from_mm(r.via_points(i, a));
      if (!um) {
        return refuse("via point " + std::to_string(i) + " " + axis_name(a) +
                      " is not a whole number of micrometres within +-2147 m");
      }
      frames.push_back(encode_command(
          Point{o.job_id, static_cast<std::uint8_t>(a), static_cast<std::uint16_t>(i), *um},
          o.command_id));
    }
  }
  const std::uint16_t sum = job_checksum(frames);
  frames.push_back(encode_command(Commit{o.job_id, b.points, sum}, o.command_id));
  return frames;
}

}  // namespace gantry::daemon::protocol
