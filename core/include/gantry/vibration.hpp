#pragma once
// Residual vibration of a lightly damped structural mode driven by a trajectory: the beam of a
// gantry swinging on its carriage. The mode of an axis obeys q'' + 2 zeta w q' + w^2 q = -a(t),
// driven by the carriage's commanded acceleration a(t). Once the motion has ended (a = 0 after
// the end time T) the mode rings freely as q(t) = Im(e^{lambda (t - T)} Z) / w_d, with the pole
// lambda = -zeta w + i w_d and Z = integral_0^T -a(tau) e^{lambda (T - tau)} dtau; its amplitude at
// T, |Z| / w_d, bounds every later deflection. Z has a closed form for a piecewise polynomial
// (each segment's acceleration times a damped complex exponential), so the residual is exact and
// cheap: O(segments). docs/vibration.md has the derivation and the measurements.
//
// Pure computation, no allocation.

#include <complex>
#include <span>
#include <string>
#include <vector>

#include "gantry/result.hpp"
#include "gantry/trajectory.hpp"

namespace gantry {

// A structural mode to keep at rest after the motion: its natural frequency [Hz], its damping
// ratio (0 <= zeta < 1), and the axes whose acceleration drives it (empty: every axis, each axis
// with a mode of its own of these parameters).
struct VibrationMode {
  double frequency_hz = 0.0;
  double damping = 0.0;
  std::vector<int> axes;
  // The robust variant (docs/vibration.md): the residual's derivative by the log-frequency,
  // times kRobustFrequencyError, is kept within the tolerance too (as ZVD zeroes it), so that a
  // mode a few per cent off the given frequency is still left nearly at rest.
  bool robust = false;
  // The band variant (docs/vibration.md): the residual itself is kept within the sensitivity
  // tolerance at frequencies across f (1 - band) .. f (1 + band) besides f, a notch as wide as
  // the frequency's uncertainty (0: none; band < 0.5).
  double band = 0.0;
};

// The frequency error the robust variant's derivative constraint is sized for (relative).
inline constexpr double kRobustFrequencyError = 0.1;
// Frequencies a band mode's residual is constrained at on each side of f, evenly spaced out to
// the band's edge: 2 (f (1 +- band / 2) and the edges), docs/vibration.md measures 1 against 2.
inline constexpr int kBandProbesPerSide = 2;

// The frequencies [Hz] off the nominal one where a band mode's residual is constrained, lowest
// first (empty without a band).
std::vector<double> band_frequencies(const VibrationMode& mode);

// The predicted residual of one mode on one axis: the amplitude of the free oscillation left at
// the end of the motion [mm].
struct ModeResidual {
  int mode = 0;  // index into the list of modes
  int axis = 0;
  double frequency_hz = 0.0;
  double damping = 0.0;
  double residual = 0.0;
  // |d(Z / w_d) / d ln f| x kRobustFrequencyError [mm]: to first order, the residual's change
  // when the frequency is that far off.
  double sensitivity = 0.0;
  // The largest residual over band_frequencies() [mm] (0 without a band).
  double band_residual = 0.0;
};

// Frequency finite and > 0, damping within [0, 1), band within [0, 0.5), axes within [0, axes) and
// not repeated.
Status validate_modes(std::span<const VibrationMode> modes, int axes);

// |Z| / w_d of the mode driven by axis `axis` of `traj` (see above) [mm].
double residual_amplitude(const Trajectory& traj, int axis, double frequency_hz, double damping);

// Z itself (above), the mode's free oscillation at the end of `traj` as a complex number, and the
// pole lambda: for a trajectory A followed by B, Z = e^{lambda T_B} Z_A + Z_B, so the Zs of
// pieces laid end to end (the windows of a windowed plan) add up.
std::complex<double> residual_phasor(const Trajectory& traj, int axis, double frequency_hz,
                                     double damping);
std::complex<double> mode_pole(double frequency_hz, double damping);
// w_d = w sqrt(1 - zeta^2) [rad/s]: |Z| / w_d is the amplitude.
double damped_angular_frequency(double frequency_hz, double damping);

// d(Z / w_d) / d ln f (central differences in the frequency): how fast the residual phasor turns
// with a frequency error.
std::complex<double> residual_sensitivity(const Trajectory& traj, int axis, double frequency_hz,
                                          double damping);

// The residual of every mode on every axis it acts on, in the order of `modes` then axes.
std::vector<ModeResidual> mode_residuals(const Trajectory& traj,
                                         std::span<const VibrationMode> modes);

// "4 Hz, damping 0.02" for messages.
std::string describe(const VibrationMode& mode);

}  // namespace gantry
