#include "gantry/interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <string>

extern "C" {
// LAPACK: solves A X = B for a general band matrix (LU with partial pivoting).
void dgbsv_(const int* n, const int* kl, const int* ku, const int* nrhs, double* ab,
            const int* ldab, int* ipiv, double* b, const int* ldb, int* info);
}

namespace gantry {

std::string axis_name(int axis) {
  static const char* kNames[] = {"x", "y", "z"};
  if (axis >= 0 && axis < 3) return kNames[axis];
  return "axis " + std::to_string(axis + 1);
}

namespace {

// How many derivatives the method makes continuous at inner via points, and imposes at each end.
int continuity_order(Method m) { return m == Method::k434 ? 2 : 3; }
int start_orders(Method m) { return can_impose_start_jerk(m) ? 3 : 2; }
int end_orders(Method m) { return can_impose_end_jerk(m) ? 3 : 2; }

// d^r/dtau^r of tau^i at tau = 1 is i! / (i - r)!; at tau = 0 it is r! for i == r, else 0.
double falling_factorial(int i, int r) {
  double f = 1.0;
  for (int m = 0; m < r; ++m) f *= static_cast<double>(i - m);
  return f;
}

Status check_boundary(const std::vector<double>& values, int axes, const char* end,
                      const char* what) {
  if (!values.empty() && static_cast<int>(values.size()) != axes) {
    return {ErrorCode::kDimensionMismatch, std::string(end) + " " + what + " has " +
                                               std::to_string(values.size()) + " values for " +
                                               std::to_string(axes) + " axes"};
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return {ErrorCode::kBadBoundary, std::string(end) + " " + what + " of axis " +
                                           axis_name(static_cast<int>(i)) + " is not finite"};
    }
  }
  return {};
}

double value_or_zero(const std::vector<double>& v, int axis) { return v.empty() ? 0.0 : v[axis]; }

}  // namespace

Status validate_interpolation(Method method, const Eigen::Ref<const Eigen::MatrixXd>& via_points,
                              std::span<const double> durations, const BoundaryState& start,
                              const BoundaryState& end) {
  const int points = static_cast<int>(via_points.rows());
  const int axes = static_cast<int>(via_points.cols());
  if (axes < 1) return {ErrorCode::kDimensionMismatch, "via points have no axis"};
  if (points < min_via_points(method)) {
    return {ErrorCode::kTooFewViaPoints, std::string("method ") + to_string(method) +
                                             " needs at least " +
                                             std::to_string(min_via_points(method)) +
                                             " via points, the job has " + std::to_string(points)};
  }
  if (static_cast<int>(durations.size()) != points - 1) {
    return {ErrorCode::kDimensionMismatch, std::to_string(points) + " via points need " +
                                               std::to_string(points - 1) + " durations, got " +
                                               std::to_string(durations.size())};
  }
  for (std::size_t k = 0; k < durations.size(); ++k) {
    if (!std::isfinite(durations[k]) || !(durations[k] > 0.0)) {
      return {ErrorCode::kBadDuration, "duration " + std::to_string(k + 1) + " (via point " +
                                           std::to_string(k + 1) + " to " + std::to_string(k + 2) +
                                           ") is " + std::to_string(durations[k]) +
                                           "; durations must be finite and positive"};
    }
  }
  for (int i = 0; i < points; ++i) {
    for (int a = 0; a < axes; ++a) {
      if (!std::isfinite(via_points(i, a))) {
        return {ErrorCode::kBadPosition, "via point " + std::to_string(i + 1) + ", axis " +
                                             axis_name(a) + " is not a finite number"};
      }
    }
  }
  const struct {
    const BoundaryState& state;
    const char* name;
  } ends[] = {{start, "start"}, {end, "end"}};
  for (const auto& e : ends) {
    if (Status s = check_boundary(e.state.velocity, axes, e.name, "velocity"); !s) return s;
    if (Status s = check_boundary(e.state.acceleration, axes, e.name, "acceleration"); !s) return s;
    if (Status s = check_boundary(e.state.jerk, axes, e.name, "jerk"); !s) return s;
  }
  if (!start.jerk.empty() && !can_impose_start_jerk(method)) {
    return {ErrorCode::kBoundaryNotImposable,
            std::string("method ") + to_string(method) +
                " cannot impose a start jerk (only 545 and 5455 can); remove it or change method"};
  }
  if (!end.jerk.empty() && !can_impose_end_jerk(method)) {
    return {ErrorCode::kBoundaryNotImposable,
            std::string("method ") + to_string(method) +
                " cannot impose an end jerk (only 5455 can); remove it or change method"};
  }
  return {};
}

Status Interpolator::build(Method method, const Eigen::Ref<const Eigen::MatrixXd>& via_points,
                           std::span<const double> durations, const BoundaryState& start,
                           const BoundaryState& end, Trajectory& out) {
  if (Status s = validate_interpolation(method, via_points, durations, start, end); !s) return s;

  const int n = static_cast<int>(durations.size());
  const int axes = static_cast<int>(via_points.cols());
  const int R = continuity_order(method);

  // Unknowns: the normalised coefficients of every segment, segment after segment.
  fill_segment_degrees(method, n, degrees_);
  offsets_.resize(n + 1);
  offsets_[0] = 0;
  for (int k = 0; k < n; ++k) offsets_[k + 1] = offsets_[k] + degrees_[k] + 1;
  const int N = offsets_[n];

  entries_.resize(static_cast<std::size_t>(N) * kMaxEntriesPerRow);
  entry_count_.assign(N, 0);
  rhs_.assign(static_cast<std::size_t>(N) * axes, 0.0);

  int row = 0;
  auto add = [&](int col, double value) {
    entries_[static_cast<std::size_t>(row) * kMaxEntriesPerRow + entry_count_[row]++] = {col,
                                                                                         value};
  };
  auto set_rhs = [&](int axis, double value) {
    rhs_[static_cast<std::size_t>(axis) * N + row] = value;
  };

  // Rows in the order of the unknowns they touch, so that the matrix is banded.
  // Start: position and the imposed derivatives at tau = 0 of segment 0, scaled by T_0^r.
  add(offsets_[0], 1.0);
  for (int a = 0; a < axes; ++a) set_rhs(a, via_points(0, a));
  ++row;
  for (int r = 1; r <= start_orders(method); ++r) {
    add(offsets_[0] + r, falling_factorial(r, r));
    const double Tr = std::pow(durations[0], r);
    const std::vector<double>& given =
        r == 1 ? start.velocity : (r == 2 ? start.acceleration : start.jerk);
    for (int a = 0; a < axes; ++a) set_rhs(a, value_or_zero(given, a) * Tr);
    ++row;
  }
  for (int k = 0; k < n; ++k) {
    // End of segment k reaches via point k + 1.
    for (int i = 0; i <= degrees_[k]; ++i) add(offsets_[k] + i, 1.0);
    for (int a = 0; a < axes; ++a) set_rhs(a, via_points(k + 1, a));
    ++row;
    if (k + 1 == n) break;
    // Segment k + 1 starts at via point k + 1 ...
    add(offsets_[k + 1], 1.0);
    for (int a = 0; a < axes; ++a) set_rhs(a, via_points(k + 1, a));
    ++row;
    // ... with the same derivatives up to order R. Both sides are scaled by (T_k T_k+1)^(r/2)
    // so that the row stays O(1) when neighbouring durations differ by orders of magnitude.
    const double left = std::sqrt(durations[k + 1] / durations[k]);
    const double right = 1.0 / left;
    for (int r = 1; r <= R; ++r) {
      const double lr = std::pow(left, r), rr = std::pow(right, r);
      for (int i = r; i <= degrees_[k]; ++i) add(offsets_[k] + i, lr * falling_factorial(i, r));
      add(offsets_[k + 1] + r, -rr * falling_factorial(r, r));
      ++row;
    }
  }
  // End: the imposed derivatives at tau = 1 of the last segment.
  for (int r = 1; r <= end_orders(method); ++r) {
    const int k = n - 1;
    for (int i = r; i <= degrees_[k]; ++i) add(offsets_[k] + i, falling_factorial(i, r));
    const double Tr = std::pow(durations[k], r);
    const std::vector<double>& given =
        r == 1 ? end.velocity : (r == 2 ? end.acceleration : end.jerk);
    for (int a = 0; a < axes; ++a) set_rhs(a, value_or_zero(given, a) * Tr);
    ++row;
  }
  if (row != N) {
    return {ErrorCode::kSingularSystem, "internal: " + std::to_string(row) + " equations for " +
                                            std::to_string(N) + " unknowns"};
  }

  // Band widths from the assembled rows, then LAPACK band storage.
  int kl = 0, ku = 0;
  for (int i = 0; i < N; ++i) {
    for (int e = 0; e < entry_count_[i]; ++e) {
      const int col = entries_[static_cast<std::size_t>(i) * kMaxEntriesPerRow + e].col;
      kl = std::max(kl, i - col);
      ku = std::max(ku, col - i);
    }
  }
  const int ldab = 2 * kl + ku + 1;
  band_.assign(static_cast<std::size_t>(ldab) * N, 0.0);
  for (int i = 0; i < N; ++i) {
    for (int e = 0; e < entry_count_[i]; ++e) {
      const Entry& en = entries_[static_cast<std::size_t>(i) * kMaxEntriesPerRow + e];
      band_[static_cast<std::size_t>(en.col) * ldab + (kl + ku + i - en.col)] += en.value;
    }
  }
  pivots_.resize(N);
  int info = 0;
  dgbsv_(&N, &kl, &ku, &axes, band_.data(), &ldab, pivots_.data(), rhs_.data(), &N, &info);
  if (info != 0) {
    return {ErrorCode::kSingularSystem, "the interpolation system is singular (LAPACK dgbsv info " +
                                            std::to_string(info) + ")"};
  }

  out.reset(axes, durations, degrees_);
  for (int k = 0; k < n; ++k) {
    for (int a = 0; a < axes; ++a) {
      double* c = out.coefficients(k, a);
      for (int i = 0; i <= degrees_[k]; ++i)
        c[i] = rhs_[static_cast<std::size_t>(a) * N + offsets_[k] + i];
    }
  }
  return {};
}

Result<Trajectory> interpolate(const InterpolationInput& in) {
  Interpolator solver;
  Trajectory traj;
  if (Status s = solver.build(in, traj); !s) return s.error();
  return traj;
}

}  // namespace gantry
