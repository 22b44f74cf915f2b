#pragma once
// The residual constraints of the vibration-aware retiming (suppress_modes.hpp), internal to
// core/src/planning: per mode and axis its residual |Z| / w_d, for a robust mode its
// sensitivity to a frequency error, for a band mode its residual at the band's frequencies
// (vibration.hpp), in that order. Both come from phasors Z at a few
// frequencies ("probes"), and phasors add up over pieces laid end to end, so a windowed plan is
// evaluated window by window and a change in one window costs that window only.
//
// Pure computation.

#include <complex>
#include <span>
#include <vector>

#include "gantry/trajectory.hpp"
#include "gantry/vibration.hpp"

namespace gantry::planning {

class ResidualConstraints {
 public:
  using Complex = std::complex<double>;

  // Residuals are bounded by `residual_tolerance`, sensitivities by `sensitivity_tolerance` [mm].
  ResidualConstraints(std::span<const VibrationMode> modes, int axes, double residual_tolerance,
                      double sensitivity_tolerance);

  int probes() const { return static_cast<int>(probes_.size()); }
  int size() const { return static_cast<int>(constraints_.size()); }
  // Whether constraint c is a robust mode's sensitivity (else a residual).
  bool is_sensitivity(int c) const { return constraints_[c].minus >= 0; }

  // Z of every probe for `piece` alone, into out[0, probes()).
  void phasors(const Trajectory& piece, std::span<Complex> out) const;
  // `acc` holds the Zs of a motion; a piece of `duration` whose own Zs are `then` follows it:
  // acc becomes the Zs of both (acc = e^{lambda duration} acc + then, per probe).
  void append(std::span<Complex> acc, std::span<const Complex> then, double duration) const;
  // The constraints' values [mm] from the Zs of a whole motion, into out[0, size()).
  void values(std::span<const Complex> z, std::span<double> out) const;
  // The same over each one's bound: within the tolerances where every one is <= 1.
  void ratios(std::span<const Complex> z, std::span<double> out) const;

 private:
  struct Probe {
    int axis;
    double frequency_hz, damping;
    Complex pole;
    double wd;
  };
  // A residual (probe `at`) or a sensitivity (the difference of probes `plus` and `minus`).
  struct Constraint {
    int at = -1, plus = -1, minus = -1;
    double log_step = 0.0;
    double bound = 0.0;
  };
  std::vector<Probe> probes_;
  std::vector<Constraint> constraints_;
};

}  // namespace gantry::planning
