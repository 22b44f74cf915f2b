#include "gantry/interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "band_lu.hpp"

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

  rhs_.assign(static_cast<std::size_t>(N) * axes, 0.0);

  // The rows are written straight into LAPACK band storage; the band widths they need are a
  // property of the method and the number of segments, found by one pass over the rows'
  // structure (`sizing`) when either changes, and kept for the rebuilds an optimiser makes.
  const bool sizing = !(widths_known_ && widths_method_ == method && widths_segments_ == n);
  int kl = sizing ? 0 : kl_, ku = sizing ? 0 : ku_, ldab = 2 * kl + ku + 1;
  int row = 0;
  bool dry = sizing;  // the pass over the structure only
  auto add = [&](int col, double value) {
    if (dry) {
      kl = std::max(kl, row - col);
      ku = std::max(ku, col - row);
      return;
    }
    band_[static_cast<std::size_t>(col) * ldab + (kl + ku + row - col)] += value;
  };
  auto set_rhs = [&](int axis, double value) {
    rhs_[static_cast<std::size_t>(axis) * N + row] = value;
  };
  auto boundary_row = [&](int segment, int r, double t_power, bool at_end) {
    boundary_rows_.push_back({row, segment, r, t_power, at_end});
    for (int a = 0; a < axes; ++a)
      boundary_rhs_.push_back(rhs_[static_cast<std::size_t>(a) * N + row]);
  };

  factorised_ = false;
  // Rows in the order of the unknowns they touch, so that the matrix is banded.
  auto assemble = [&]() {
    row = 0;
    continuity_rows_.clear();
    boundary_rows_.clear();
    boundary_rhs_.clear();
    via_rows_.assign(2 * static_cast<std::size_t>(n + 1), -1);
    // Start: position and the imposed derivatives at tau = 0 of segment 0, scaled by T_0^r.
    add(offsets_[0], 1.0);
    for (int a = 0; a < axes; ++a) set_rhs(a, via_points(0, a));
    via_rows_[1] = row;
    ++row;
    double Tr = 1.0;
    for (int r = 1; r <= start_orders(method); ++r) {
      add(offsets_[0] + r, falling_factorial(r, r));
      Tr *= durations[0];
      const std::vector<double>& given =
          r == 1 ? start.velocity : (r == 2 ? start.acceleration : start.jerk);
      for (int a = 0; a < axes; ++a) set_rhs(a, value_or_zero(given, a) * Tr);
      boundary_row(0, r, Tr, false);
      ++row;
    }
    for (int k = 0; k < n; ++k) {
      // End of segment k reaches via point k + 1.
      for (int i = 0; i <= degrees_[k]; ++i) add(offsets_[k] + i, 1.0);
      for (int a = 0; a < axes; ++a) set_rhs(a, via_points(k + 1, a));
      via_rows_[2 * static_cast<std::size_t>(k + 1)] = row;
      ++row;
      if (k + 1 == n) break;
      // Segment k + 1 starts at via point k + 1 ...
      add(offsets_[k + 1], 1.0);
      for (int a = 0; a < axes; ++a) set_rhs(a, via_points(k + 1, a));
      via_rows_[2 * static_cast<std::size_t>(k + 1) + 1] = row;
      ++row;
      // ... with the same derivatives up to order R. Both sides are scaled by (T_k T_k+1)^(r/2)
      // so that the row stays O(1) when neighbouring durations differ by orders of magnitude.
      const double left = std::sqrt(durations[k + 1] / durations[k]);
      const double right = 1.0 / left;
      double lr = 1.0, rr = 1.0;  // left^r, right^r (products: std::pow was a tenth of the time)
      for (int r = 1; r <= R; ++r) {
        lr *= left;
        rr *= right;
        for (int i = r; i <= degrees_[k]; ++i) add(offsets_[k] + i, lr * falling_factorial(i, r));
        add(offsets_[k + 1] + r, -rr * falling_factorial(r, r));
        continuity_rows_.push_back({row, k, r, lr});
        ++row;
      }
    }
    // End: the imposed derivatives at tau = 1 of the last segment.
    Tr = 1.0;
    for (int r = 1; r <= end_orders(method); ++r) {
      const int k = n - 1;
      for (int i = r; i <= degrees_[k]; ++i) add(offsets_[k] + i, falling_factorial(i, r));
      Tr *= durations[k];
      const std::vector<double>& given =
          r == 1 ? end.velocity : (r == 2 ? end.acceleration : end.jerk);
      for (int a = 0; a < axes; ++a) set_rhs(a, value_or_zero(given, a) * Tr);
      boundary_row(k, r, Tr, true);
      ++row;
    }
  };
  if (sizing) {
    assemble();
    kl_ = kl;
    ku_ = ku;
    widths_known_ = true;
    widths_method_ = method;
    widths_segments_ = n;
    ldab = 2 * kl + ku + 1;
    dry = false;
  }
  band_.assign(static_cast<std::size_t>(ldab) * N, 0.0);
  assemble();
  if (row != N) {
    return {ErrorCode::kSingularSystem, "internal: " + std::to_string(row) + " equations for " +
                                            std::to_string(N) + " unknowns"};
  }
  pivots_.resize(N);
  if (const int info = band_lu_factor(band_.data(), ldab, N, kl, ku, pivots_.data()); info != 0) {
    return {ErrorCode::kSingularSystem,
            "the interpolation system is singular (zero pivot in column " + std::to_string(info) +
                " of the band LU)"};
  }
  band_lu_solve(band_.data(), ldab, N, kl, ku, pivots_.data(), rhs_.data(), axes, false);

  factorised_ = true;
  unknowns_ = N;
  axes_ = axes;
  segments_ = n;
  ldab_ = ldab;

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

// The coefficients c solve A(T) c = b(T, via points). Differentiating, A dc = db - dA c, so
// every sensitivity is one more solve with the factorisation of A; the right-hand sides are
// sparse. Continuity row (junction k | k + 1, order r) reads L - R = 0 with
// L = (T_k+1 / T_k)^(r/2) sum_i i!/(i-r)! c_k,i and R = (T_k / T_k+1)^(r/2) r! c_k+1,r; by
// log T_k+1 it changes by (r/2)(L + R) = r L (as L = R at the solution), by log T_k by -r L.
// A boundary row's right-hand side is given * T^r, whose derivative by log T is r times it.
Status Interpolator::sensitivities(std::span<const int> via_rows,
                                   std::vector<double>& d_log_duration,
                                   std::vector<double>& d_position,
                                   std::vector<double>* d_boundary) {
  if (!factorised_) {
    return {ErrorCode::kBadInput, "internal: sensitivities() needs a successful build() first"};
  }
  const int N = unknowns_, n = segments_, axes = axes_;
  const std::size_t NN = static_cast<std::size_t>(N);
  const int boundary_columns = d_boundary != nullptr ? boundary_value_count() : 0;
  const int columns = n * axes + static_cast<int>(via_rows.size()) + boundary_columns;
  sensitivity_rhs_.assign(NN * columns, 0.0);
  auto column = [&](int m, int a) {
    return &sensitivity_rhs_[(static_cast<std::size_t>(m) * axes + a) * NN];
  };
  for (const ContinuityRow& cr : continuity_rows_) {
    const int r = cr.order, k = cr.segment;
    for (int a = 0; a < axes; ++a) {
      const double* c = &rhs_[  // the solution since build()
          static_cast<std::size_t>(a) * NN + offsets_[k]];
      double sum = 0.0;
      for (int i = r; i <= degrees_[k]; ++i) sum += falling_factorial(i, r) * c[i];
      const double change = r * cr.left_power * sum;  // d(row) / d log T_k+1
      column(k + 1, a)[cr.row] -= change;
      column(k, a)[cr.row] += change;
    }
  }
  for (std::size_t b = 0; b < boundary_rows_.size(); ++b) {
    const BoundaryRow& br = boundary_rows_[b];
    for (int a = 0; a < axes; ++a) {
      column(br.segment, a)[br.row] += br.order * boundary_rhs_[b * axes + a];
    }
  }
  for (std::size_t v = 0; v < via_rows.size(); ++v) {
    const int p = via_rows[v];
    if (p < 0 || p > n) {
      return {ErrorCode::kBadInput,
              "internal: via point row " + std::to_string(p) + " out of range for sensitivities()"};
    }
    double* col = &sensitivity_rhs_[(static_cast<std::size_t>(n) * axes + v) * NN];
    for (int side = 0; side < 2; ++side) {
      const int row = via_rows_[2 * static_cast<std::size_t>(p) + side];
      if (row >= 0) col[row] = 1.0;
    }
  }
  // A boundary value enters only its own row, as given * T^order.
  const std::size_t boundary_first = static_cast<std::size_t>(n) * axes + via_rows.size();
  for (int b = 0; b < boundary_columns; ++b) {
    sensitivity_rhs_[(boundary_first + b) * NN + boundary_rows_[b].row] = boundary_rows_[b].t_power;
  }
  band_lu_solve(band_.data(), ldab_, N, kl_, ku_, pivots_.data(), sensitivity_rhs_.data(), columns,
                false);
  const auto at = [&](std::size_t c) {
    return sensitivity_rhs_.begin() + static_cast<std::ptrdiff_t>(c * NN);
  };
  d_log_duration.assign(at(0), at(static_cast<std::size_t>(n) * axes));
  d_position.assign(at(static_cast<std::size_t>(n) * axes), at(boundary_first));
  if (d_boundary != nullptr) d_boundary->assign(at(boundary_first), sensitivity_rhs_.end());
  return {};
}

// With A c = b and the sensitivity right-hand sides s_m = db/dθ - (dA/dθ) c of
// sensitivities(), d phi / d θ = (d phi / d c)^T A^-1 s_m = lambda^T s_m, where A^T lambda =
// d phi / d c: one transposed solve, then the sparse s_m as there.
Status Interpolator::adjoint_gradient(std::span<double> adjoint, std::span<const int> via_rows,
                                      std::span<double> d_log_duration,
                                      std::span<double> d_position, std::span<double> d_boundary) {
  if (!factorised_) {
    return {ErrorCode::kBadInput, "internal: adjoint_gradient() needs a successful build() first"};
  }
  const int N = unknowns_, n = segments_, axes = axes_;
  const std::size_t NN = static_cast<std::size_t>(N);
  if (adjoint.size() != NN * axes || static_cast<int>(d_log_duration.size()) != n ||
      d_position.size() != via_rows.size() * axes ||
      (!d_boundary.empty() && d_boundary.size() != boundary_rows_.size() * axes)) {
    return {ErrorCode::kDimensionMismatch, "internal: wrong sizes in adjoint_gradient()"};
  }
  band_lu_solve(band_.data(), ldab_, N, kl_, ku_, pivots_.data(), adjoint.data(), axes, true);
  std::fill(d_log_duration.begin(), d_log_duration.end(), 0.0);
  for (const ContinuityRow& cr : continuity_rows_) {
    const int r = cr.order, k = cr.segment;
    for (int a = 0; a < axes; ++a) {
      const double* c = &rhs_[static_cast<std::size_t>(a) * NN + offsets_[k]];
      double sum = 0.0;
      for (int i = r; i <= degrees_[k]; ++i) sum += falling_factorial(i, r) * c[i];
      const double change =
          r * cr.left_power * sum * adjoint[static_cast<std::size_t>(a) * NN + cr.row];
      d_log_duration[k + 1] -= change;
      d_log_duration[k] += change;
    }
  }
  for (std::size_t b = 0; b < boundary_rows_.size(); ++b) {
    const BoundaryRow& br = boundary_rows_[b];
    for (int a = 0; a < axes; ++a) {
      d_log_duration[br.segment] += br.order * boundary_rhs_[b * axes + a] *
                                    adjoint[static_cast<std::size_t>(a) * NN + br.row];
    }
  }
  for (std::size_t v = 0; v < via_rows.size(); ++v) {
    const int p = via_rows[v];
    if (p < 0 || p > n) {
      return {ErrorCode::kBadInput, "internal: via point row " + std::to_string(p) +
                                        " out of range for adjoint_gradient()"};
    }
    for (int a = 0; a < axes; ++a) {
      double d = 0.0;
      for (int side = 0; side < 2; ++side) {
        const int row = via_rows_[2 * static_cast<std::size_t>(p) + side];
        if (row >= 0) d += adjoint[static_cast<std::size_t>(a) * NN + row];
      }
      d_position[v * axes + a] = d;
    }
  }
  for (std::size_t b = 0; b < boundary_rows_.size() && !d_boundary.empty(); ++b) {
    const BoundaryRow& br = boundary_rows_[b];
    for (int a = 0; a < axes; ++a) {
      d_boundary[b * axes + a] = br.t_power * adjoint[static_cast<std::size_t>(a) * NN + br.row];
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
