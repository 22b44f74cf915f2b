#pragma once
// Identifying a lightly damped structural mode from a drive's actual positions after a move: once
// the setpoints rest, what the encoder shows is the rigid axis settling (fast, not oscillating)
// plus the mode ringing freely, y(t) = c + e^{-sigma t} (A cos(w_d t) + B sin(w_d t)). The fit is
// least squares in all five parameters by variable projection: c, A, B are linear and solved
// exactly for every (sigma, w_d), which Levenberg-Marquardt refines from the best frequency of a
// grid. The mode's natural frequency is sqrt(w_d^2 + sigma^2) / 2 pi, its damping ratio
// sigma / sqrt(w_d^2 + sigma^2) (docs/vibration.md, "Identifying the mode").
//
// Pure computation: samples in, parameters out.

#include <span>

#include "gantry/result.hpp"

namespace gantry::cli {

struct ModeFit {
  double frequency_hz = 0.0;  // natural frequency
  double damping = 0.0;       // damping ratio
  double amplitude = 0.0;     // of the oscillation at the first sample [same unit as y]
  double offset = 0.0;        // c: where the axis rests
  double rms_misfit = 0.0;    // root mean square of y - model
  int samples = 0;
};

struct ModeFitOptions {
  double min_hz = 0.5;  // the grid's range; its top is clamped to a quarter of the sample rate
  double max_hz = 100.0;
};

// `y` sampled every `dt` seconds. Refuses (kBadInput, with the reason) a window shorter than two
// periods of the mode found, an oscillation not clearly above the misfit, and a growing one.
Result<ModeFit> fit_damped_mode(std::span<const double> y, double dt, const ModeFitOptions& o = {});
// The same for samples taken at `t` [s] (increasing, as many as `y`): a trace whose loop woke
// late or missed periods (docs/trace.md, t_woke).
Result<ModeFit> fit_damped_mode(std::span<const double> t, std::span<const double> y,
                                const ModeFitOptions& o = {});

}  // namespace gantry::cli
