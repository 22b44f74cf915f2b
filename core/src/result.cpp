#include "gantry/result.hpp"

namespace gantry {

const char* to_string(ErrorCode code) {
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
  }
  return "unknown";
}

}  // namespace gantry
