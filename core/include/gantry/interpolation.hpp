#pragma once
// Builds the 434 / 445 / 545 / 5455 trajectory through given via points with given segment
// durations (docs/math.md). The coefficients of all segments are the unknowns of one banded
// linear system (position at both ends of every segment, continuity of v, a and j where the
// method has it, the boundary values it imposes), solved in O(n) with LAPACK's banded LU.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "gantry/method.hpp"
#include "gantry/result.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

// Velocity, acceleration and jerk at one end of the trajectory, one value per axis.
// An empty velocity or acceleration vector means zero on every axis. An empty jerk vector means
// "not given": zero where the method imposes jerk at that end, nothing where it cannot. A jerk
// given at an end where the method cannot impose one is an error, never silently dropped.
struct BoundaryState {
  std::vector<double> velocity;
  std::vector<double> acceleration;
  std::vector<double> jerk;
};

struct InterpolationInput {
  Method method = Method::k5455;
  Eigen::MatrixXd via_points;     // one row per via point, one column per axis [mm]
  std::vector<double> durations;  // one per segment (rows - 1) [s]
  BoundaryState start;
  BoundaryState end;
};

// Checks an interpolation request without solving it: the same errors build() would return.
Status validate_interpolation(Method method, const Eigen::Ref<const Eigen::MatrixXd>& via_points,
                              std::span<const double> durations, const BoundaryState& start,
                              const BoundaryState& end);

// Reusable solver: keeps its workspace between calls, so an optimiser that re-interpolates the
// same job thousands of times does not allocate after the first call.
class Interpolator {
 public:
  Status build(Method method, const Eigen::Ref<const Eigen::MatrixXd>& via_points,
               std::span<const double> durations, const BoundaryState& start,
               const BoundaryState& end, Trajectory& out);
  Status build(const InterpolationInput& in, Trajectory& out) {
    return build(in.method, in.via_points, in.durations, in.start, in.end, out);
  }

  // Derivatives of the coefficients of the last successful build(), from its factorisation (one
  // more banded solve with many right-hand sides, no new interpolation): what a gradient-based
  // optimiser needs instead of one re-interpolation per variable. Coefficient i of segment k is
  // unknown `offset(k) + i`, `unknowns()` per axis.
  //   d_log_duration[(m * axes + a) * unknowns() + offset(k) + i]
  //       = d c(k, a, i) / d log T_m                      for every segment m and axis a;
  //   d_position[v * unknowns() + offset(k) + i]
  //       = d c(k, a, i) / d via_points(via_rows[v], a)  (the same for every axis a; a via
  //         point's coordinate moves only its own axis).
  //   (*d_boundary)[b * unknowns() + offset(k) + i]
  //       = d c(k, a, i) / d (boundary value b of axis a), when d_boundary is given: the imposed
  //         boundary values in the order of boundary_value_count() (the same for every axis).
  // The vectors are resized; reusing them makes repeated calls allocation-free.
  Status sensitivities(std::span<const int> via_rows, std::vector<double>& d_log_duration,
                       std::vector<double>& d_position, std::vector<double>* d_boundary = nullptr);
  // The adjoint form, for the gradient of one scalar function phi of the coefficients of the
  // last build (and of anything else, added by the caller): given d phi / d c in `adjoint`
  // (unknowns() x axes, column-major, coefficient order as above; overwritten), writes
  //   d_log_duration[m]          = sum over c of (d phi / d c) (d c / d log T_m), m < segments,
  //   d_position[v * axes + a]   = the same for via_points(via_rows[v], a),
  //   d_boundary[b * axes + a]   = the same for boundary value b of axis a (empty: not wanted).
  // One transposed banded solve with `axes` right-hand sides, whatever the number of segments:
  // the gradient of a long job costs O(segments), where sensitivities() costs O(segments^2).
  Status adjoint_gradient(std::span<double> adjoint, std::span<const int> via_rows,
                          std::span<double> d_log_duration, std::span<double> d_position,
                          std::span<double> d_boundary = {});
  int unknowns() const { return unknowns_; }
  // The boundary values the last build() imposed, per axis: the start's velocity, acceleration
  // (and jerk where the method imposes it), then the end's; boundary_value(b) says which.
  int boundary_value_count() const { return static_cast<int>(boundary_rows_.size()); }
  struct BoundaryValue {
    bool at_end;
    int order;  // 1 velocity, 2 acceleration, 3 jerk
  };
  BoundaryValue boundary_value(int b) const {
    return {boundary_rows_[b].at_end, boundary_rows_[b].order};
  }
  int offset(int segment) const { return offsets_[segment]; }

 private:
  std::vector<int> degrees_;
  std::vector<int> offsets_;
  std::vector<double> band_;  // LAPACK band storage
  std::vector<double> rhs_;   // unknowns x axes, column-major; the solution after build()
  std::vector<int> pivots_;

  // What sensitivities() needs from the last build.
  struct ContinuityRow {
    int row, segment, order;  // segment k | k + 1 junction, derivative order
    double left_power;        // (T_k+1 / T_k)^(order / 2)
  };
  struct BoundaryRow {
    int row, segment, order;  // right-hand side = given value * T_segment^order
    double t_power;           // T_segment^order
    bool at_end;
  };
  bool factorised_ = false;
  int unknowns_ = 0, axes_ = 0, segments_ = 0, kl_ = 0, ku_ = 0, ldab_ = 0;
  // The band widths kl_, ku_ hold for this method and number of segments.
  bool widths_known_ = false;
  Method widths_method_ = Method::k5455;
  int widths_segments_ = 0;
  std::vector<ContinuityRow> continuity_rows_;
  std::vector<BoundaryRow> boundary_rows_;
  std::vector<double> boundary_rhs_;  // axes values per boundary row, before the solve
  std::vector<int> via_rows_;         // two rows per via point: reached by, start of a segment
  std::vector<double> sensitivity_rhs_;
};

// One-shot convenience wrapper around Interpolator.
Result<Trajectory> interpolate(const InterpolationInput& in);

// Human name of an axis for messages: x, y, z, then "axis 4", ...
std::string axis_name(int axis);

}  // namespace gantry
