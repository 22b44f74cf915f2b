#include "gantry/motion/local_headroom.hpp"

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

double WindowRanges::peak(int order, int axis) const {
  const Interval& r = d[order - 1][axis];
  return std::max(std::fabs(r.lo), std::fabs(r.hi));
}

WindowRanges window_ranges(const Trajectory& traj, double t0, double t1) {
  WindowRanges out;
  out.axes = std::min(traj.axes(), protocol::kMaxAxes);
  if (traj.segments() == 0) return out;
  t0 = std::clamp(t0, 0.0, traj.duration());
  t1 = std::clamp(t1, t0, traj.duration());
  bool first = true;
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
      // Derivatives in x are w T times those in time, per order: the ranges of the piece are
      // those of the restricted polynomial divided by (w T)^r. A piece of no length is the value
      // at one instant, taken from the segment itself.
      Interval piece[3];
      if (w * T > kTinyWindow) {
        poly::Range r[3];
        poly::derivative_ranges(q, deg, r);
        double scale = 1.0;
        for (int d = 0; d < 3; ++d) {
          scale /= w * T;
          piece[d] = {r[d].min * scale, r[d].max * scale};
        }
      } else {
        const AxisState s = traj.state_in(k, a, start + u0 * T);
        piece[0] = {s.v, s.v};
        piece[1] = {s.a, s.a};
        piece[2] = {s.j, s.j};
      }
      for (int d = 0; d < 3; ++d) {
        Interval& o = out.d[d][a];
        o.lo = first ? piece[d].lo : std::min(o.lo, piece[d].lo);
        o.hi = first ? piece[d].hi : std::max(o.hi, piece[d].hi);
      }
    }
    first = false;
    if (start + T >= t1) break;
  }
  return out;
}

namespace {

double symmetric(double lo, double hi) { return std::min(std::fabs(lo), std::fabs(hi)); }

}  // namespace

HeadroomSearch::HeadroomSearch() : bins_(new WindowRanges[kBins]) {}

void HeadroomSearch::ranges(double t0, double t1, WindowRanges& out) {
  const int b0 = std::clamp(static_cast<int>(std::floor((t0 - start_) / width_)), 0, kBins - 1);
  const int b1 = std::clamp(static_cast<int>(std::floor((t1 - start_) / width_)), b0, kBins - 1);
  for (; known_ <= b1; ++known_) {
    const double from = start_ + known_ * width_ - offset_;
    bins_[known_] = window_ranges(*traj_, from, from + width_);
  }
  out = bins_[b0];
  for (int b = b0 + 1; b <= b1; ++b) {
    for (int d = 0; d < 3; ++d) {
      for (int i = 0; i < axes_; ++i) {
        out.d[d][i].lo = std::min(out.d[d][i].lo, bins_[b].d[d][i].lo);
        out.d[d][i].hi = std::max(out.d[d][i].hi, bins_[b].d[d][i].hi);
      }
    }
  }
}

namespace {

// Interval arithmetic: every product of a value in x and one in y lies in the result.
Interval times(Interval x, Interval y) {
  const double c[4] = {x.lo * y.lo, x.lo * y.hi, x.hi * y.lo, x.hi * y.hi};
  return {std::min({c[0], c[1], c[2], c[3]}), std::max({c[0], c[1], c[2], c[3]})};
}
Interval plus(Interval x, Interval y) { return {x.lo + y.lo, x.hi + y.hi}; }
Interval scaled(double k, Interval x) { return {k * x.lo, k * x.hi}; }  // k >= 0
bool within(Interval x, double lo, double hi) { return x.lo >= lo && x.hi <= hi; }

}  // namespace

bool HeadroomSearch::passes(const FeedProfile& p, const Limits& machine) {
  const double T = p.duration(), h = T / kPieces;
  const double d1 = p.bound_d1(), d2 = p.bound_at(0.0);
  FeedState fa = p.at(0.0);
  WindowRanges w;
  for (int m = 0; m < kPieces; ++m) {
    const double ta = h * m, tb = h * (m + 1);
    const FeedState fb = p.at(tb);
    // The rate on this piece: r is monotone on an S-ramp (between its ends); r' changes by at
    // most d2 per second, so it lies within (r'(ta) + r'(tb) -+ d2 h) / 2 (and within +-d1);
    // r'' takes the values of the phases in force.
    const Interval r{std::min(fa.r, fb.r), std::max(fa.r, fb.r)};
    const Interval dr{std::max(-d1, (fa.dr + fb.dr - d2 * h) / 2),
                      std::min(d1, (fa.dr + fb.dr + d2 * h) / 2)};
    const Interval ddr = p.ddr_range(ta, tb);
    const Interval r2 = times(r, r), r3 = times(r2, r);
    ranges(fa.tau, fb.tau, w);
    // v = p' r, a = p'' r^2 + p' r', j = p''' r^3 + 3 p'' r r' + p' r'': each term's interval,
    // summed, holds every value the drive can see on the piece.
    for (int i = 0; i < axes_; ++i) {
      const AxisLimits& l = machine.axes[i];
      const Interval& v = w.d[0][i];
      const Interval& a = w.d[1][i];
      const Interval& j = w.d[2][i];
      if (!within(times(v, r), l.v_min, l.v_max)) return false;
      if (!within(plus(times(a, r2), times(v, dr)), l.a_min, l.a_max)) return false;
      const Interval jerk =
          plus(plus(times(j, r3), scaled(3.0, times(times(a, r), dr))), times(v, ddr));
      if (!within(jerk, l.j_min, l.j_max)) return false;
    }
    fa = fb;
  }
  return true;
}

LocalRamp HeadroomSearch::find(const Trajectory& traj, double offset, double tau_end,
                               const FeedState& from, double target, const Limits& machine,
                               FeedProfile& out, double first_start, int max_starts) {
  LocalRamp best;
  const double r0 = from.r;
  if (std::fabs(from.dr) > 0 || !(r0 >= 0) || !(target >= 0) || traj.segments() == 0 ||
      target == r0) {
    return best;
  }
  tau_end = std::min(tau_end, offset + traj.duration());
  if (!(tau_end > from.tau)) return best;
  traj_ = &traj;
  offset_ = offset;
  start_ = std::max(from.tau, first_start);
  width_ = std::max(kBinS, (tau_end - start_) / (kBins - 1));
  known_ = 0;
  axes_ = std::min({traj.axes(), protocol::kMaxAxes, static_cast<int>(machine.axes.size())});
  // The ladder of r' and r'' bounds: from twice what an axis at the machine's velocity limit
  // allows (a_i / v_i, j_i / v_i; a plan's velocity is mostly below it) down by 0.6 a step.
  // Faster ramps come first, so the first that passes is the shortest of the ladder there.
  double d1 = 1e9, d2 = 1e9;
  for (int i = 0; i < axes_; ++i) {
    const AxisLimits& l = machine.axes[i];
    const double v = symmetric(l.v_min, l.v_max);
    d1 = std::min(d1, 2 * symmetric(l.a_min, l.a_max) / v);
    d2 = std::min(d2, 2 * symmetric(l.j_min, l.j_max) / v);
  }
  // Starts every two bins of job time for the first 0.25 s, then spaced out a tenth of the way
  // already gone (a hold that must wait long waits at most ~10 % longer than it had to, and the
  // search stays short); from rest only here (a rate of 0 never gets anywhere).
  const double first = std::max(from.tau, first_start);
  if (r0 == 0 && first > from.tau) return best;
  for (double tau0 = first; tau0 < tau_end;
       tau0 += std::max(2 * width_, 0.1 * (tau0 - from.tau - 0.25))) {
    if (best.candidates == max_starts) {
      best.unfinished = true;
      best.next_start = tau0;
      break;
    }
    ++best.candidates;
    FeedState start = from;
    start.tau = tau0;
    // r' and r'' bounds on two ladders (the r'' bound sets the jerk step at the ramp's start,
    // V r'', the r' bound the acceleration's, V r'), fastest first along each.
    bool late = true;
    double s1 = 1.0;
    for (int k1 = 0; k1 < kScales; ++k1, s1 *= 0.5) {
      double s2 = 1.0;
      for (int k2 = 0; k2 < kScales; ++k2, s2 *= 0.5) {
        const RampBounds b{d1 * s1, d2 * s2};
        FeedProfile p;
        if (!FeedProfile::ramp_after(start, 0.0, target, b, p)) return best;
        const double tau1 = p.at(p.duration()).tau;
        if (tau1 > tau_end) break;  // slower ramps sweep more: none of them ends in time
        late = false;
        if (!passes(p, machine)) continue;
        const double wait = r0 > 0 ? (tau0 - from.tau) / r0 : 0.0;
        if (!FeedProfile::ramp_after(from, wait, target, b, out)) return best;
        best.found = true;
        best.wait_s = wait;
        best.ramp_s = p.duration();
        best.tau0 = tau0;
        best.tau1 = tau1;
        best.bins = known_;
        return best;
      }
    }
    if (late) break;  // not even the fastest ramp ends before the end: no later start will
    if (r0 == 0) break;
  }
  best.bins = known_;
  return best;
}

}  // namespace gantry::daemon::motion
