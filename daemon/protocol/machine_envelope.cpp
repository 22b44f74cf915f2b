#include "gantry/protocol/machine_envelope.hpp"

#include <cmath>
#include <cstdio>

#include "gantry/interpolation.hpp"
#include "gantry/protocol/rejection.hpp"

namespace gantry::daemon::protocol {

namespace {
std::string format(const char* fmt, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}
std::string format1(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}
}  // namespace

std::optional<JobViolation> check_job(const PlanRequest& r, const MachineEnvelope& m) {
  const int axes = m.axes();
  if (r.via_points.cols() != axes || static_cast<int>(r.limits.axes.size()) != axes) {
    JobViolation v;
    v.code = ProtocolError::kWrongAxisCount;
    v.message = "job has " + std::to_string(r.via_points.cols()) + " axes and " +
                std::to_string(r.limits.axes.size()) + " limit entries, machine has " +
                std::to_string(axes) + " axes";
    return v;
  }
  for (int i = 0; i < r.via_points.rows(); ++i) {
    for (int a = 0; a < axes; ++a) {
      const double p = r.via_points(i, a);
      if (!(p >= m.workspace_min[a] && p <= m.workspace_max[a])) {
        JobViolation v;
        v.code = ProtocolError::kOutsideWorkspace;
        v.axis = a;
        v.point = i;
        v.message = "via point " + std::to_string(i) + " " + axis_name(a) + " = " +
                    format("%.3f mm is outside the workspace [%.3f", p, m.workspace_min[a]) +
                    format1(", %.3f] mm", m.workspace_max[a]);
        return v;
      }
    }
  }
  static const char* kNames[] = {"velocity", "acceleration", "jerk"};
  static const char* kUnits[] = {"mm/s", "mm/s^2", "mm/s^3"};
  for (int a = 0; a < axes; ++a) {
    const AxisLimits& j = r.limits.axes[a];
    const AxisLimits& c = m.limits.axes[a];
    const double job_lo[] = {j.v_min, j.a_min, j.j_min};
    const double job_hi[] = {j.v_max, j.a_max, j.j_max};
    const double mach_lo[] = {c.v_min, c.a_min, c.j_min};
    const double mach_hi[] = {c.v_max, c.a_max, c.j_max};
    for (int q = 0; q < 3; ++q) {
      JobViolation v;
      v.axis = a;
      v.quantity = q;
      if (!(std::isfinite(job_lo[q]) && std::isfinite(job_hi[q]) && job_lo[q] < 0.0 &&
            job_hi[q] > 0.0)) {
        v.code = ProtocolError::kBadLimit;
        v.message = axis_name(a) + " " + kNames[q] + " limit " +
                    format("[%g, %g] needs min < 0 < max", job_lo[q], job_hi[q]);
        return v;
      }
      if (job_hi[q] > mach_hi[q] || job_lo[q] < mach_lo[q]) {
        v.code = ProtocolError::kAboveMachineLimit;
        v.message = axis_name(a) + " " + kNames[q] + " limit " +
                    format("[%g, %g] ", job_lo[q], job_hi[q]) + kUnits[q] +
                    " exceeds the machine limit " + format("[%g, %g] ", mach_lo[q], mach_hi[q]) +
                    kUnits[q];
        return v;
      }
    }
  }
  if (auto c = check_job_caps(r, m.caps)) {
    JobViolation v;
    v.code = c->code;
    v.index = c->index;
    v.message = c->message;
    return v;
  }
  return std::nullopt;
}

std::uint8_t rejection_field(const JobViolation& v) {
  return v.axis < 0 ? kWholeFrame : static_cast<std::uint8_t>(v.axis);
}

std::uint16_t rejection_index(const JobViolation& v) {
  const int i = v.index >= 0                                 ? v.index
                : v.code == ProtocolError::kOutsideWorkspace ? v.point
                                                             : v.quantity;
  return static_cast<std::uint16_t>(i < 0 ? 0 : i);
}

PlanRequest request_for_machine(const Job& job, const MachineEnvelope& machine) {
  PlanRequest r = job.request;
  if (!job.has_limits) r.limits = machine.limits;
  return r;
}

std::optional<JobViolation> check_job(const Job& job, const MachineEnvelope& machine) {
  return check_job(request_for_machine(job, machine), machine);
}

}  // namespace gantry::daemon::protocol
