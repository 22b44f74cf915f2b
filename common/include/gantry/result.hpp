#pragma once
// Errors are values: every fallible call in the project (core/, drivers/, daemon/, sim/) returns a
// Status or a Result<T> carrying a code that a program can branch on and a message that a person
// can read. Header-only (target gantry_result), so that the drivers, which do not link core, use
// the same vocabulary as the planner.

#include <string>
#include <utility>
#include <variant>

namespace gantry {

enum class ErrorCode {
  kOk = 0,
  kTooFewViaPoints,       // the method needs more via points than the job has
  kBadDuration,           // a segment duration is not finite or not positive
  kBadPosition,           // a via point coordinate is not finite
  kBadBoundary,           // a boundary value is not finite
  kBoundaryNotImposable,  // the method cannot impose this boundary value (e.g. end jerk for 545)
  kDimensionMismatch,     // sizes of the inputs disagree (axes, durations, boundary vectors)
  kSingularSystem,        // the interpolation system could not be solved (should not happen)
  kBadLimits,             // a kinematic limit is not finite or has the wrong sign
  kInfeasible,            // no timing meets the limits (e.g. a boundary velocity above its limit)
  kBudgetExhausted,       // the optimiser ran out of its budget before finding any feasible plan
  kOutsideWorkspace,      // the planned path leaves the workspace (soft limits)
  kBadInput,              // a malformed file, option or value outside the categories above
  // What the operating system refused or lacks (drivers, the daemon's start):
  kNotFound,     // a named resource does not exist (a network interface)
  kUnsupported,  // the kernel or platform lacks what is asked for (no AF_CAN)
  kUnavailable,  // it exists but cannot be used now (an interface that is down)
  kSystem,       // a system call failed otherwise; the message carries errno's text
};

// Short stable name of a code, for logs and JSON ("too_few_via_points").
constexpr const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kOk:
      return "ok";
    case ErrorCode::kTooFewViaPoints:
      return "too_few_via_points";
    case ErrorCode::kBadDuration:
      return "bad_duration";
    case ErrorCode::kBadPosition:
      return "bad_position";
    case ErrorCode::kBadBoundary:
      return "bad_boundary";
    case ErrorCode::kBoundaryNotImposable:
      return "boundary_not_imposable";
    case ErrorCode::kDimensionMismatch:
      return "dimension_mismatch";
    case ErrorCode::kSingularSystem:
      return "singular_system";
    case ErrorCode::kBadLimits:
      return "bad_limits";
    case ErrorCode::kInfeasible:
      return "infeasible";
    case ErrorCode::kBudgetExhausted:
      return "budget_exhausted";
    case ErrorCode::kOutsideWorkspace:
      return "outside_workspace";
    case ErrorCode::kBadInput:
      return "bad_input";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kUnsupported:
      return "unsupported";
    case ErrorCode::kUnavailable:
      return "unavailable";
    case ErrorCode::kSystem:
      return "system";
  }
  return "unknown";
}

struct Error {
  ErrorCode code = ErrorCode::kOk;
  std::string message;
};

class Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : error_{code, std::move(message)} {}
  Status(Error e) : error_(std::move(e)) {}  // NOLINT(google-explicit-constructor): errors convert
  static Status ok() { return {}; }
  bool is_ok() const { return error_.code == ErrorCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  ErrorCode code() const { return error_.code; }
  const std::string& message() const { return error_.message; }
  const Error& error() const { return error_; }

 private:
  Error error_;
};

template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
  Result(Status status) : v_(status.error()) {}  // NOLINT(google-explicit-constructor)
  bool is_ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return is_ok(); }
  const T& value() const& { return std::get<T>(v_); }
  T& value() & { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const Error& error() const { return std::get<Error>(v_); }
  Status status() const { return is_ok() ? Status{} : Status{error()}; }

 private:
  std::variant<T, Error> v_;
};

}  // namespace gantry
