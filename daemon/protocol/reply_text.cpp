#include "gantry/protocol/reply_text.hpp"

#include <cstdio>
#include <type_traits>

namespace gantry::daemon::protocol {

std::string command_name(std::uint8_t c) {
  switch (c) {
    case 0x01:
      return "BEGIN";
    case 0x10:
      return "POINT_X";
    case 0x11:
      return "POINT_Y";
    case 0x12:
      return "POINT_Z";
    case 0x20:
      return "LIMIT";
    case 0x30:
      return "CYCLE_JERK";
    case 0x40:
      return "COMMIT";
    case 0x41:
      return "START";
    case 0x42:
      return "STOP";
    case 0x43:
      return "ABORT";
    case 0x44:
      return "RESET";
    case 0x45:
      return "STATUS_REQUEST";
    case 0x46:
      return "POWER";
    case 0x47:
      return "HOLD";
    case 0x48:
      return "RESUME";
    case 0x49:
      return "OVERRIDE";
    case 0x50:
      return "JOG";
    case 0x51:
      return "JOG_DISTANCE";
    case 0x52:
      return "HOME";
    default: {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02X", c);
      return buf;
    }
  }
}

std::string to_text(const Reply& reply) {
  char buf[256];
  std::visit(
      [&](const auto& r) {
        using T = std::decay_t<decltype(r)>;
        if constexpr (std::is_same_v<T, Accepted>) {
          std::snprintf(buf, sizeof buf, "job %u: ACCEPTED %s (info %u)", r.job,
                        command_name(r.command).c_str(), r.info);
        } else if constexpr (std::is_same_v<T, Rejected>) {
          std::snprintf(buf, sizeof buf, "job %u: REJECTED %s: %s (%s; field %u, index %u)", r.job,
                        command_name(r.command).c_str(), to_string(r.code), describe(r.code),
                        r.field, r.index);
        } else if constexpr (std::is_same_v<T, PlanResult>) {
          if (r.result == ProtocolError::kOk) {
            std::snprintf(buf, sizeof buf, "job %u: PLANNED, total time %.3f s%s", r.job,
                          r.total_time_ms / 1000.0,
                          r.budget_exhausted ? " (planner budget exhausted)" : "");
          } else {
            std::snprintf(buf, sizeof buf, "job %u: PLAN FAILED: %s (%s)", r.job,
                          to_string(r.result), describe(r.result));
          }
        } else if constexpr (std::is_same_v<T, Progress>) {
          std::snprintf(buf, sizeof buf, "job %u: %s %u %% after %.3f s", r.job, to_string(r.state),
                        r.percent, r.elapsed_ms / 1000.0);
        } else if constexpr (std::is_same_v<T, StatusReply>) {
          std::snprintf(
              buf, sizeof buf,
              "STATUS %s, job %u, %u queued, last error %s, last fault %u, override %u %%",
              to_string(r.state), r.job, r.queued, to_string(r.last_error), r.last_fault,
              r.override_percent);
        } else if constexpr (std::is_same_v<T, Done>) {
          if (const auto jog = jog_ended(r)) {
            std::snprintf(buf, sizeof buf, "jog of axis %u: DONE %s, %s, after %.3f s", jog->axis,
                          to_string(r.outcome), to_string(jog->why), r.elapsed_ms / 1000.0);
          } else {
            std::snprintf(buf, sizeof buf, "job %u: DONE %s after %.3f s", r.job,
                          to_string(r.outcome), r.elapsed_ms / 1000.0);
          }
        } else if constexpr (std::is_same_v<T, Fault>) {
          char axis[16];
          if (r.axis == 0xFF) {
            std::snprintf(axis, sizeof axis, "no axis");
          } else {
            std::snprintf(axis, sizeof axis, "axis %u", r.axis);
          }
          if (r.code == FaultCode::kSkew) {
            // The detail holds both nodes and the skew (docs/job-protocol.md).
            std::snprintf(
                buf, sizeof buf, "job %u: FAULT %s (%s, nodes %u and %u, %.3f mm apart%s)", r.job,
                to_string(r.code), axis, static_cast<unsigned>(r.detail >> 24),
                static_cast<unsigned>((r.detail >> 16) & 0xFF), (r.detail & 0xFFFF) / 1000.0,
                (r.detail & 0xFFFF) == 0xFFFF ? " or more" : "");
          } else {
            std::snprintf(buf, sizeof buf, "job %u: FAULT %s (%s, detail 0x%08X)", r.job,
                          to_string(r.code), axis, static_cast<unsigned>(r.detail));
          }
        }
      },
      reply);
  return buf;
}

}  // namespace gantry::daemon::protocol
