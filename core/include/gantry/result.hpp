#pragma once
// Errors are values: every fallible call in core/ returns a Status or a Result<T> carrying a code
// that a program can branch on and a message that a person can read.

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
};

// Short stable name of a code, for logs and JSON ("too_few_via_points").
const char* to_string(ErrorCode code);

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
