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

 private:
  struct Entry {
    int col;
    double value;
  };
  static constexpr int kMaxEntriesPerRow = 2 * poly::kCoefficients;
  std::vector<int> degrees_;
  std::vector<int> offsets_;
  std::vector<Entry> entries_;    // kMaxEntriesPerRow per row
  std::vector<int> entry_count_;  // per row
  std::vector<double> band_;      // LAPACK band storage
  std::vector<double> rhs_;       // unknowns x axes, column-major
  std::vector<int> pivots_;
};

// One-shot convenience wrapper around Interpolator.
Result<Trajectory> interpolate(const InterpolationInput& in);

// Human name of an axis for messages: x, y, z, then "axis 4", ...
std::string axis_name(int axis);

}  // namespace gantry
