#include "motion/local_headroom.hpp"

#include <algorithm>
#include <cmath>

#include "gantry/polynomial.hpp"

namespace gantry::daemon::motion {

namespace {

// q(x) = c(u0 + w x): the segment's polynomial over the piece [u0, u0 + w] of its normalised
// time, itself on [0, 1] (a Taylor shift by u0, then a scaling by w).
void restrict_to(const double* c, int deg, double u0, double w, double* q) {
  double shifted[poly::kCoefficients] = {};
  // shifted_k = sum_{j >= k} C(j, k) c_j u0^(j - k) (synthetic division, repeated).
  for (int i = 0; i <= deg; ++i) shifted[i] = c[i];
  for (int k = 0; k < deg; ++k) {
    for (int i = deg - 1; i >= k; --i) shifted[i] += u0 * shifted[i + 1];
  }
  double scale = 1.0;
  for (int i = 0; i <= deg; ++i) {
    q[i] = shifted[i] * scale;
    scale *= w;
  }
}

// Ramps shorter than this do not need a window (a rate change of exactly nothing).
constexpr double kTinyWindow = 1e-12;

}  // namespace

WindowPeaks window_peaks(const Trajectory& traj, double t0, double t1) {
  WindowPeaks out;
  out.axes = std::min(traj.axes(), kMaxFeedAxes);
  if (traj.segments() == 0) return out;
  t0 = std::clamp(t0, 0.0, traj.duration());
  t1 = std::clamp(t1, t0, traj.duration());
  for (int k = traj.segment_at(t0); k < traj.segments(); ++k) {
    const double start = traj.knot(k), T = traj.segment_duration(k);
    if (k > 0 && start > t1) break;
    if (!(T > 0)) continue;
    const double u0 = std::clamp((t0 - start) / T, 0.0, 1.0);
    const double u1 = std::clamp((t1 - start) / T, 0.0, 1.0);
    const double w = u1 - u0;
    for (int a = 0; a < out.axes; ++a) {
      double q[poly::kCoefficients] = {};
      const int deg = traj.degree(k);
      restrict_to(traj.coefficients(k, a), deg, u0, w, q);
      // Derivatives in x are w T times those in time, per order: the peaks of the piece are
      // those of the restricted polynomial divided by (w T)^r. A piece of no length is the value
      // at one instant, taken from the segment itself.
      double peak[3];
      if (w * T > kTinyWindow) {
        poly::Range r[3];
        poly::derivative_ranges(q, deg, r);
        double scale = 1.0;
        for (int d = 0; d < 3; ++d) {
          scale /= w * T;
          peak[d] = std::max(std::fabs(r[d].min), std::fabs(r[d].max)) * scale;
        }
      } else {
        const AxisState s = traj.state_in(k, a, start + u0 * T);
        peak[0] = std::fabs(s.v);
        peak[1] = std::fabs(s.a);
        peak[2] = std::fabs(s.j);
      }
      out.v[a] = std::max(out.v[a], peak[0]);
      out.a[a] = std::max(out.a[a], peak[1]);
      out.j[a] = std::max(out.j[a], peak[2]);
    }
    if (start + T >= t1) break;
  }
  return out;
}

LocalRamp find_local_ramp(const Trajectory& traj, double offset, double tau_end,
                          const FeedState& from, double target, const Limits& machine, double step,
                          FeedProfile& out, int max_evaluations) {
  LocalRamp best;
  const double r0 = from.r;
  const double top = std::max(r0, target);
  if (std::fabs(from.dr) > 0 || !(r0 >= 0) || !(target >= 0) || traj.segments() == 0) return best;
  tau_end = std::min(tau_end, offset + traj.duration());
  step = std::max(step, 1e-6);
  // The first window tried is one step long; it grows to the ramp's own span until the ramp
  // ends inside it (the span grows with the window's peaks, so this is a fixed-point search
  // from below, inflated to end in a few rounds).
  double span = step;
  for (double tau0 = from.tau; tau0 < tau_end && best.evaluations < max_evaluations;) {
    bool blocked = false;
    for (int round = 0; round < 12 && best.evaluations < max_evaluations; ++round) {
      const double tau1 = std::min(tau0 + span, tau_end);
      const WindowPeaks w = window_peaks(traj, tau0 - offset, tau1 - offset);
      ++best.evaluations;
      const FeedEnvelope e = feed_envelope(std::span(w.v.data(), w.axes),
                                           std::span(w.a.data(), w.axes),
                                           std::span(w.j.data(), w.axes), machine);
      const RampBounds b = headroom_bounds(e, top);
      if (top > e.steady_rate || !(b.d1 > 0) || !(b.d2 > 0)) {
        // A peak in this window is at its limit at the ramp's top rate: no ramp over it.
        best.bound = e.bound;
        best.axis = e.axis;
        blocked = true;
        break;
      }
      FeedState start = from;
      start.tau = tau0;
      FeedProfile p;
      const double wait = r0 > 0 ? (tau0 - from.tau) / r0 : 0.0;
      if (!FeedProfile::ramp_after(start, 0.0, target, b, p)) return best;
      const double ramp_end = p.at(p.duration()).tau;
      if (ramp_end <= tau1 + 1e-12) {
        // The window holds the whole ramp, so its peaks bound every instant of it.
        start.tau = from.tau;
        if (!FeedProfile::ramp_after(start, wait, target, b, out)) return best;
        best.found = true;
        best.wait_s = wait;
        best.ramp_s = p.duration();
        best.tau0 = tau0;
        best.tau1 = ramp_end;
        return best;
      }
      if (tau1 >= tau_end) break;  // it would not end before the window does
      span = std::max(1.25 * (ramp_end - tau0), span * 1.25);
    }
    if (r0 == 0) break;  // at rest the ramp can only start here
    // The next candidate: a fraction of the ramp's span on (near a limit the span is long and
    // the step coarse; where the ramp fits, the first candidate wins), at least `step`.
    tau0 += std::max(step, blocked ? step : span / 8);
    if (blocked) span = std::max(step, span / 2);
  }
  return best;
}

}  // namespace gantry::daemon::motion
