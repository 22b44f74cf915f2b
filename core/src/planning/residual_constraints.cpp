#include "residual_constraints.hpp"

#include <cmath>

namespace gantry::planning {

namespace {

// Relative frequency step of the sensitivity's central difference: the phasor is smooth in the
// frequency, so this leaves about 1e-8 of the derivative.
constexpr double kFrequencyStep = 1e-4;

}  // namespace

ResidualConstraints::ResidualConstraints(std::span<const VibrationMode> modes, int axes,
                                         double residual_tolerance, double sensitivity_tolerance) {
  auto probe = [&](int axis, double f, double zeta) {
    probes_.push_back({axis, f, zeta, mode_pole(f, zeta), damped_angular_frequency(f, zeta)});
    return static_cast<int>(probes_.size()) - 1;
  };
  auto add = [&](const VibrationMode& m, int axis) {
    constraints_.push_back(
        {probe(axis, m.frequency_hz, m.damping), -1, -1, 0.0, residual_tolerance});
    if (m.robust) {
      const double up = m.frequency_hz * (1.0 + kFrequencyStep);
      const double down = m.frequency_hz * (1.0 - kFrequencyStep);
      constraints_.push_back({-1, probe(axis, up, m.damping), probe(axis, down, m.damping),
                              std::log(up) - std::log(down), sensitivity_tolerance});
    }
    // A band: the residual itself at every frequency across it, within what a frequency error
    // may leave (the sensitivity tolerance), so the notch is as wide as the uncertainty.
    for (double f : band_frequencies(m)) {
      constraints_.push_back({probe(axis, f, m.damping), -1, -1, 0.0, sensitivity_tolerance});
    }
  };
  for (const VibrationMode& m : modes) {
    if (m.axes.empty()) {
      for (int a = 0; a < axes; ++a) add(m, a);
    } else {
      for (int a : m.axes) add(m, a);
    }
  }
}

void ResidualConstraints::phasors(const Trajectory& piece, std::span<Complex> out) const {
  for (std::size_t p = 0; p < probes_.size(); ++p) {
    out[p] = residual_phasor(piece, probes_[p].axis, probes_[p].frequency_hz, probes_[p].damping);
  }
}

void ResidualConstraints::append(std::span<Complex> acc, std::span<const Complex> then,
                                 double duration) const {
  for (std::size_t p = 0; p < probes_.size(); ++p) {
    acc[p] = std::exp(probes_[p].pole * duration) * acc[p] + then[p];
  }
}

void ResidualConstraints::values(std::span<const Complex> z, std::span<double> out) const {
  for (std::size_t c = 0; c < constraints_.size(); ++c) {
    const Constraint& k = constraints_[c];
    if (k.at >= 0) {
      out[c] = std::abs(z[k.at]) / probes_[k.at].wd;
    } else {
      const Complex d =
          (z[k.plus] / probes_[k.plus].wd - z[k.minus] / probes_[k.minus].wd) / k.log_step;
      out[c] = std::abs(d) * kRobustFrequencyError;
    }
  }
}

void ResidualConstraints::ratios(std::span<const Complex> z, std::span<double> out) const {
  values(z, out);
  for (std::size_t c = 0; c < constraints_.size(); ++c) out[c] /= constraints_[c].bound;
}

}  // namespace gantry::planning
