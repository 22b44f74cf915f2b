#include "gantry/vibration.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <sstream>

namespace gantry {

namespace {

using Complex = std::complex<double>;

// integral_0^1 u^n e^{mu u} du for n = 0..3 into out[n]. Small |mu|: the power series (the
// closed form below cancels badly there); otherwise the closed form by repeated integration by
// parts, I_n = (e^mu - n I_{n-1}) / mu, I_0 = (e^mu - 1) / mu.
void exponential_moments(Complex mu, Complex* out) {
  if (std::abs(mu) < 1.0) {
    // sum_k mu^k / (k! (n + k + 1)): 24 terms leave less than 1e-24 of the sum for |mu| < 1.
    for (int n = 0; n < 4; ++n) {
      Complex term = 1.0, sum = 0.0;
      for (int k = 0; k < 24; ++k) {
        if (k > 0) term *= mu / static_cast<double>(k);
        sum += term / static_cast<double>(n + k + 1);
      }
      out[n] = sum;
    }
    return;
  }
  const Complex e = std::exp(mu);
  out[0] = (e - 1.0) / mu;
  for (int n = 1; n < 4; ++n) out[n] = (e - static_cast<double>(n) * out[n - 1]) / mu;
}

}  // namespace

Status validate_modes(std::span<const VibrationMode> modes, int axes) {
  for (std::size_t m = 0; m < modes.size(); ++m) {
    const VibrationMode& mode = modes[m];
    std::ostringstream os;
    os << "mode " << m + 1 << ": ";
    if (!std::isfinite(mode.frequency_hz) || mode.frequency_hz <= 0.0) {
      os << "the frequency must be finite and > 0 Hz, got " << mode.frequency_hz;
      return Error{ErrorCode::kBadInput, os.str()};
    }
    if (!std::isfinite(mode.damping) || mode.damping < 0.0 || mode.damping >= 1.0) {
      os << "the damping ratio must be within [0, 1) (an oscillating mode), got " << mode.damping;
      return Error{ErrorCode::kBadInput, os.str()};
    }
    if (!std::isfinite(mode.band) || mode.band < 0.0 || mode.band >= 0.5) {
      os << "the band must be within [0, 0.5) (a relative half-width: 0.1 is +-10 %), got "
         << mode.band;
      return Error{ErrorCode::kBadInput, os.str()};
    }
    for (std::size_t i = 0; i < mode.axes.size(); ++i) {
      const int a = mode.axes[i];
      if (a < 0 || a >= axes) {
        os << "axis " << a << " is not one of the job's " << axes << " axes";
        return Error{ErrorCode::kBadInput, os.str()};
      }
      for (std::size_t j = 0; j < i; ++j) {
        if (mode.axes[j] == a) {
          os << "axis " << a << " is listed twice";
          return Error{ErrorCode::kBadInput, os.str()};
        }
      }
    }
  }
  return {};
}

std::vector<double> band_frequencies(const VibrationMode& mode) {
  std::vector<double> out;
  if (!(mode.band > 0.0)) return out;
  for (int k = -kBandProbesPerSide; k <= kBandProbesPerSide; ++k) {
    if (k != 0) out.push_back(mode.frequency_hz * (1.0 + mode.band * k / kBandProbesPerSide));
  }
  return out;
}

double damped_angular_frequency(double frequency_hz, double damping) {
  return 2.0 * std::numbers::pi * frequency_hz * std::sqrt(1.0 - damping * damping);
}

Complex mode_pole(double frequency_hz, double damping) {
  return {-damping * 2.0 * std::numbers::pi * frequency_hz,
          damped_angular_frequency(frequency_hz, damping)};
}

double residual_amplitude(const Trajectory& traj, int axis, double frequency_hz, double damping) {
  return std::abs(residual_phasor(traj, axis, frequency_hz, damping)) /
         damped_angular_frequency(frequency_hz, damping);
}

Complex residual_phasor(const Trajectory& traj, int axis, double frequency_hz, double damping) {
  const Complex lambda = mode_pole(frequency_hz, damping);
  const double end = traj.duration();
  Complex z = 0.0;
  for (int k = 0; k < traj.segments(); ++k) {
    const double d = traj.segment_duration(k);
    const double* c = traj.coefficients(k, axis);
    const int deg = traj.degree(k);
    // The acceleration on the segment in normalised time: a(tau) = p''(tau) / d^2, degree <= 3.
    double acc[4] = {0.0, 0.0, 0.0, 0.0};
    for (int n = 2; n <= deg; ++n) acc[n - 2] = n * (n - 1) * c[n] / (d * d);
    // In u = 1 - tau (time left to the segment's end, normalised): B(u) = a(1 - u).
    double b[4] = {0.0, 0.0, 0.0, 0.0};
    for (int n = 0; n < 4; ++n) {
      // (1 - u)^n expanded: binomial coefficients with alternating signs.
      double binom = 1.0;
      for (int m = 0; m <= n; ++m) {
        b[m] += acc[n] * binom * ((m % 2) != 0 ? -1.0 : 1.0);
        binom = binom * (n - m) / (m + 1);
      }
    }
    // Segment k's share: integral over its time of -a e^{lambda (T - t)} dt
    //   = e^{lambda (T - t_{k+1})} d integral_0^1 -B(u) e^{lambda d u} du.
    Complex moments[4];
    exponential_moments(lambda * d, moments);
    Complex share = 0.0;
    for (int n = 0; n < 4; ++n) share -= b[n] * moments[n];
    z += std::exp(lambda * (end - traj.knot(k + 1))) * d * share;
  }
  return z;
}

Complex residual_sensitivity(const Trajectory& traj, int axis, double frequency_hz,
                             double damping) {
  constexpr double h = 1e-4;  // relative: the phasor is smooth in f, 1e-8 left of the derivative
  const double up = frequency_hz * (1.0 + h), down = frequency_hz * (1.0 - h);
  return (residual_phasor(traj, axis, up, damping) / damped_angular_frequency(up, damping) -
          residual_phasor(traj, axis, down, damping) / damped_angular_frequency(down, damping)) /
         (std::log(up) - std::log(down));
}

std::vector<ModeResidual> mode_residuals(const Trajectory& traj,
                                         std::span<const VibrationMode> modes) {
  std::vector<ModeResidual> out;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    const VibrationMode& mode = modes[m];
    const std::vector<double> band = band_frequencies(mode);
    auto add = [&](int axis) {
      double worst = 0.0;
      for (double f : band)
        worst = std::max(worst, residual_amplitude(traj, axis, f, mode.damping));
      out.push_back({static_cast<int>(m), axis, mode.frequency_hz, mode.damping,
                     residual_amplitude(traj, axis, mode.frequency_hz, mode.damping),
                     std::abs(residual_sensitivity(traj, axis, mode.frequency_hz, mode.damping)) *
                         kRobustFrequencyError,
                     worst});
    };
    if (mode.axes.empty()) {
      for (int a = 0; a < traj.axes(); ++a) add(a);
    } else {
      for (int a : mode.axes) add(a);
    }
  }
  return out;
}

std::string describe(const VibrationMode& mode) {
  std::ostringstream os;
  os << mode.frequency_hz << " Hz, damping " << mode.damping << (mode.robust ? ", robust" : "");
  if (mode.band > 0.0) os << ", band +-" << mode.band * 100.0 << " %";
  return os.str();
}

}  // namespace gantry
