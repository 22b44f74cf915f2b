#pragma once
// A multi-axis piecewise-polynomial trajectory with shared knot times: every axis passes the
// via points at the same instants. Segment k covers [knot(k), knot(k+1)] and is stored per axis
// as a polynomial of degree <= 5 in normalised time tau = (t - knot(k)) / T_k, which keeps the
// coefficients on the scale of the positions whatever the time scale.

#include <span>
#include <vector>

#include "gantry/polynomial.hpp"

namespace gantry {

// Position and its first four time derivatives of one axis at one instant.
struct AxisState {
  double p = 0.0;  // position [mm]
  double v = 0.0;  // velocity [mm/s]
  double a = 0.0;  // acceleration [mm/s^2]
  double j = 0.0;  // jerk [mm/s^3]
  double s = 0.0;  // snap [mm/s^4]
};

class Trajectory {
 public:
  Trajectory() = default;

  // Shapes the trajectory for the given segment durations and degrees, zeroing all coefficients.
  // Reuses the storage it already has, so re-planning the same job size does not allocate.
  void reset(int axes, std::span<const double> durations, std::span<const int> degrees);

  int axes() const { return axes_; }
  int segments() const { return static_cast<int>(durations_.size()); }
  double duration() const { return knots_.empty() ? 0.0 : knots_.back(); }
  double knot(int k) const { return knots_[k]; }
  double segment_duration(int k) const { return durations_[k]; }
  int degree(int k) const { return degrees_[k]; }
  std::span<const double> durations() const { return durations_; }

  // Normalised coefficients of segment k, axis `axis`: kCoefficients values, lowest degree first.
  double* coefficients(int k, int axis) {
    return &coefficients_[(static_cast<std::size_t>(k) * axes_ + axis) * poly::kCoefficients];
  }
  const double* coefficients(int k, int axis) const {
    return &coefficients_[(static_cast<std::size_t>(k) * axes_ + axis) * poly::kCoefficients];
  }

  // Segment holding time t; t outside [0, duration] is clamped to the first / last segment.
  int segment_at(double t) const;
  // Like segment_at, searching forward from `hint` first (sequential sampling is O(1) per call).
  int segment_at(double t, int hint) const;

  // State of one axis at time t; t is clamped to [0, duration].
  AxisState state(int axis, double t) const { return state_in(segment_at(t), axis, t); }
  // State of one axis at time t, evaluated on segment k (t clamped to that segment).
  AxisState state_in(int k, int axis, double t) const;

 private:
  int axes_ = 0;
  std::vector<double> durations_;
  std::vector<double> knots_;  // segments() + 1 values, knots_[0] = 0
  std::vector<int> degrees_;
  std::vector<double> coefficients_;
};

}  // namespace gantry
