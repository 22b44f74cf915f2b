// Point-to-point moves from the axes' S-curves (point_to_point.hpp, docs/planning.md).

#include "gantry/point_to_point.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "gantry/extrema.hpp"
#include "gantry/s_curve.hpp"

namespace gantry {

namespace {

using Phases = std::array<JerkPhase, 7>;

// Knots closer than this fraction of the move are one knot (rounding apart): no segment of a
// plan is shorter.
constexpr double kSameKnot = 1e-12;
// No jerk phase of a profile the plan is built from is shorter than this fraction of the move.
// The knot times are absolute, so a phase of d seconds in a move of T is resolved to about
// 1e-16 T / d relative (a 48 us jerk phase at the end of a 100-hour move: 1e-6, and the plan's
// end velocity came out that far from zero). Lowering the jerk limit of such a profile
// lengthens its short phases, at a cost in time of about this fraction per phase.
constexpr double kMinPhase = 1e-6;
// Relative slack for "a scaled copy of the lead's profile stays within this axis's limits":
// the final time scaling removes anything of this order.
constexpr double kFollowSlack = 1e-12;

// Position and its derivatives up to the snap at one instant.
struct Derivatives {
  double d[5] = {0.0, 0.0, 0.0, 0.0, 0.0};  // p, v, a, j, s
};

// Walks an S-curve forward in time, keeping the integral of its position too. Before 0 it is
// at rest at 0, after its end at rest at its distance. The zeros its structure guarantees are
// set exactly rather than left to rounding: an acceleration of 5e-12 mm/s^2 left over at the
// start of a cruise of 1.8e5 s would put the position 0.08 mm off.
class ProfileCursor {
 public:
  explicit ProfileCursor(const SCurve& curve) : phases_(curve.phases), distance_(curve.distance) {}

  // To time t (never backwards). At a phase boundary the cursor is in the phase that starts
  // there; the callers only ask for instants strictly inside phases.
  void advance_to(double t) {
    while (now_ < t) {
      if (i_ == phases_.size()) {
        integral_ += p_ * (t - now_);
        now_ = t;
        return;
      }
      const double end = start_ + phases_[i_].duration;
      const double to = std::min(t, end);
      if (to > now_) step(phases_[i_].jerk, to - now_);
      now_ = std::max(now_, to);
      if (to >= end) {
        start_ = end;
        ++i_;
        if (i_ == 3) a_ = 0.0;  // the acceleration trapezoid is over: cruise
        if (i_ == phases_.size()) p_ = distance_, v_ = 0.0, a_ = 0.0;
      }
    }
    // At the end of a phase, past any phase of no duration that follows (a midpoint can fall
    // on the empty cruise between two phases of the same jerk).
    while (i_ < phases_.size() && !(phases_[i_].duration > 0.0) && now_ >= start_) ++i_;
  }
  // Integral of the position, position, velocity, acceleration, jerk (0 outside the profile).
  double integral() const { return integral_; }
  double value(int r) const {
    switch (r) {
      case 0:
        return p_;
      case 1:
        return v_;
      case 2:
        return a_;
      default:
        return now_ > 0.0 && i_ < phases_.size() ? phases_[i_].jerk : 0.0;
    }
  }

 private:
  void step(double j, double h) {
    integral_ += h * (p_ + h * (0.5 * v_ + h * (a_ / 6.0 + h * j / 24.0)));
    p_ += h * (v_ + h * (0.5 * a_ + h * j / 6.0));
    v_ += h * (a_ + 0.5 * h * j);
    a_ += h * j;
  }

  const Phases& phases_;
  double distance_;
  std::size_t i_ = 0;
  double start_ = 0.0, now_ = 0.0;
  double p_ = 0.0, v_ = 0.0, a_ = 0.0, integral_ = 0.0;
};

// A profile averaged over the window [t - window, t], at ascending times (window 0: the profile
// itself). Averaging turns every jerk step into a linear ramp of the window's width; each
// derivative of the average is the difference quotient of the next lower one.
class SmoothedProfile {
 public:
  SmoothedProfile(const SCurve& curve, double window) : now_(curve), lag_(curve), window_(window) {}
  Derivatives at(double t) {
    Derivatives out;
    now_.advance_to(t);
    if (window_ == 0.0) {
      for (int r = 0; r < 4; ++r) out.d[r] = now_.value(r);
      return out;
    }
    lag_.advance_to(t - window_);
    out.d[0] = (now_.integral() - lag_.integral()) / window_;
    for (int r = 1; r < 5; ++r) out.d[r] = (now_.value(r - 1) - lag_.value(r - 1)) / window_;
    return out;
  }

 private:
  ProfileCursor now_, lag_;
  double window_;
};

// Normalised coefficients (tau in [0, 1] over a segment of duration T) of the polynomial whose
// derivatives at the segment's midpoint are `m`: the Taylor series in T (tau - 1/2), expanded.
void midpoint_taylor(const Derivatives& m, double T, double* c) {
  double q[5];  // Taylor coefficients in u = tau - 1/2
  double f = 1.0;
  for (int r = 0; r < 5; ++r) {
    q[r] = m.d[r] * f;
    f *= T / (r + 1);
  }
  // c_i = sum_{r >= i} q_r C(r, i) (-1/2)^(r - i)
  static constexpr double kBinomial[5][5] = {
      {1, 0, 0, 0, 0}, {1, 1, 0, 0, 0}, {1, 2, 1, 0, 0}, {1, 3, 3, 1, 0}, {1, 4, 6, 4, 1}};
  for (int i = 0; i < poly::kCoefficients; ++i) c[i] = 0.0;
  for (int r = 0; r < 5; ++r) {
    double h = 1.0;
    for (int i = r; i >= 0; --i) {
      c[i] += q[r] * kBinomial[r][i] * h;
      h *= -0.5;
    }
  }
}

// Instants where the profile's jerk changes (from 0 before the start to 0 after the end), and
// the ends of the ramps that averaging puts there.
void add_knots(const Phases& phases, double window, std::vector<double>& out) {
  double t = 0.0, jerk = 0.0;
  auto add = [&](double at) {
    out.push_back(at);
    if (window > 0.0) out.push_back(at + window);
  };
  for (const JerkPhase& p : phases) {
    if (!(p.duration > 0.0)) continue;
    if (p.jerk != jerk) add(t);
    jerk = p.jerk;
    t += p.duration;
  }
  if (jerk != 0.0) add(t);
}

// Exact ranges of velocity, acceleration and jerk of a profile that starts at rest.
struct Ranges {
  double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {0.0, 0.0, 0.0};
  void include(int r, double x) {
    lo[r] = std::min(lo[r], x);
    hi[r] = std::max(hi[r], x);
  }
};
Ranges ranges_of(const Phases& phases) {
  Ranges out;
  double v = 0.0, a = 0.0;
  for (const JerkPhase& p : phases) {
    if (!(p.duration > 0.0)) continue;
    const double h = p.duration, j = p.jerk;
    if (j != 0.0) {
      const double tz = -a / j;  // the velocity's turning point, if inside the phase
      if (tz > 0.0 && tz < h) out.include(0, v + a * tz + 0.5 * j * tz * tz);
    }
    v += h * (a + 0.5 * h * j);
    a += h * j;
    out.include(0, v);
    out.include(1, a);
    out.include(2, j);
  }
  return out;
}

// Whether c times a profile with ranges `r` stays within `l`.
bool scaled_copy_fits(const Ranges& r, double c, const AxisLimits& l) {
  const double hi[3] = {l.v_max, l.a_max, l.j_max}, lo[3] = {l.v_min, l.a_min, l.j_min};
  for (int q = 0; q < 3; ++q) {
    const double a = c * r.lo[q], b = c * r.hi[q];
    if (std::max(a, b) > hi[q] * (1.0 + kFollowSlack)) return false;
    if (std::min(a, b) < lo[q] * (1.0 + kFollowSlack)) return false;
  }
  return true;
}

// The S-curve with lower jerk limits if one of its jerk phases is shorter than `min_phase`.
SCurve with_min_phase(const SCurve& curve, const AxisLimits& limits, double min_phase) {
  SCurve s = curve;
  AxisLimits l = limits;
  for (int it = 0; it < 60; ++it) {
    double shortest = HUGE_VAL;
    for (const JerkPhase& p : s.phases) {
      if (p.jerk != 0.0 && p.duration > 0.0) shortest = std::min(shortest, p.duration);
    }
    if (shortest >= min_phase) break;
    // Jerk limits lower by f make a phase of duration A / J longer by 1 / f, one of a
    // trapezoid that does not reach A (duration ~ J^-1/2) by f^-1/2: iterate.
    const double f = std::max(shortest / min_phase, 1e-3);
    l.j_max *= f;
    l.j_min *= f;
    s = s_curve(curve.distance, l);
  }
  return s;
}

// One move from rest to rest: the trajectory of all axes (not yet scaled to tightness) and its
// knots.
struct Layout {
  double optimum = 0.0;  // the jerk-limited optimum of the move (the slowest axis's S-curve)
  Trajectory shape;
  int through_knot = -1;  // the knot where the move passes the middle point, if asked for
  bool straight = true;   // every moving axis follows the lead: the path is the chord
};

enum class AxisKind { kStill, kFollows, kOwn };

// Lays out the move from `from` to `to` with the method's segment degrees. With `through` (a
// point on the chord), a knot is put where the move passes it, if the path is straight.
std::optional<Layout> lay_out(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                              const Limits& limits, Method method, double ramp,
                              const Eigen::RowVectorXd* through = nullptr) {
  const int axes = static_cast<int>(from.size());
  std::vector<SCurve> curves(axes);
  int lead = 0;
  for (int a = 0; a < axes; ++a) {
    curves[a] = s_curve(to[a] - from[a], limits.axes[a]);
    if (curves[a].duration() > curves[lead].duration()) lead = a;
  }
  const double optimum = curves[lead].duration();
  if (!(optimum > 0.0) || !std::isfinite(optimum)) return std::nullopt;
  const double min_phase = kMinPhase * optimum;
  for (int a = 0; a < axes; ++a) curves[a] = with_min_phase(curves[a], limits.axes[a], min_phase);
  const double t_lead = curves[lead].duration();
  const double window = method == Method::k434 ? 0.0 : ramp * optimum;
  const double t_end = t_lead + window;
  const Phases& lead_phases = curves[lead].phases;
  const double lead_distance = curves[lead].distance;
  const Ranges lead_ranges = ranges_of(lead_phases);

  Layout out;
  out.optimum = optimum;
  std::vector<AxisKind> kind(axes, AxisKind::kStill);
  std::vector<SCurve> own(axes);
  std::vector<double> knots = {0.0, t_end};
  add_knots(lead_phases, window, knots);
  for (int a = 0; a < axes; ++a) {
    if (a == lead) {
      kind[a] = AxisKind::kFollows;
    } else if (curves[a].distance != 0.0) {
      const double c = curves[a].distance / lead_distance;
      if (scaled_copy_fits(lead_ranges, c, limits.axes[a])) {
        kind[a] = AxisKind::kFollows;
      } else {
        // Its own S-curve stretched to the lead's duration: every derivative r drops by
        // stretch^r, so it stays within its limits.
        kind[a] = AxisKind::kOwn;
        out.straight = false;
        const double stretch = t_lead / curves[a].duration();
        own[a] = curves[a];
        for (JerkPhase& p : own[a].phases) {
          p.duration *= stretch;
          p.jerk /= stretch * stretch * stretch;
        }
        add_knots(own[a].phases, window, knots);
      }
    }
  }

  // The instant the move passes the middle point: the lead's smoothed position is monotone.
  double t_through = -1.0;
  if (through != nullptr && out.straight) {
    const double target = (*through)[lead] - from[lead];
    double lo = 0.0, hi = t_end;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      SmoothedProfile s(curves[lead], window);
      const double x = s.at(mid).d[0];
      ((lead_distance > 0.0 ? x < target : x > target) ? lo : hi) = mid;
    }
    t_through = 0.5 * (lo + hi);
    if (t_through < 1e-9 * t_end || t_through > (1.0 - 1e-9) * t_end) return std::nullopt;
    knots.push_back(t_through);
  }

  // Sorted, without duplicates; the ends and the through instant keep their exact times.
  std::sort(knots.begin(), knots.end());
  std::vector<double> unique;
  for (double t : knots) {
    t = std::clamp(t, 0.0, t_end);
    const bool fixed = t == 0.0 || t == t_end || t == t_through;
    if (!unique.empty() && t - unique.back() < kSameKnot * t_end) {
      if (fixed) unique.back() = t;
      continue;
    }
    unique.push_back(t);
  }
  if (t_through >= 0.0) {
    out.through_knot =
        static_cast<int>(std::find(unique.begin(), unique.end(), t_through) - unique.begin());
  }

  // Every profile is a polynomial between two knots: its coefficients from its derivatives at
  // the segment's midpoint (the interpolation through the knot positions would give the same
  // polynomials, in exact arithmetic; in floating point it loses them when a segment of a
  // millisecond sits next to a cruise of a day).
  const int n = static_cast<int>(unique.size()) - 1;
  std::vector<double> durations(n);
  for (int k = 0; k < n; ++k) durations[k] = unique[k + 1] - unique[k];
  std::vector<int> degrees;
  fill_segment_degrees(method, n, degrees);
  out.shape.reset(axes, durations, degrees);
  SmoothedProfile lead_profile(curves[lead], window);
  std::vector<SmoothedProfile> own_profiles;
  own_profiles.reserve(axes);
  for (int a = 0; a < axes; ++a) own_profiles.emplace_back(own[a], window);
  for (int k = 0; k < n; ++k) {
    const double mid = 0.5 * (unique[k] + unique[k + 1]);
    const Derivatives s = lead_profile.at(mid);
    for (int a = 0; a < axes; ++a) {
      Derivatives d;
      if (kind[a] == AxisKind::kFollows) {
        const double c = curves[a].distance / lead_distance;
        for (int r = 0; r < 5; ++r) d.d[r] = c * s.d[r];
      } else if (kind[a] == AxisKind::kOwn) {
        d = own_profiles[a].at(mid);
      }
      d.d[0] += from[a];
      midpoint_taylor(d, durations[k], out.shape.coefficients(k, a));
    }
  }
  return out;
}

// Positions of the trajectory at its knots, with the requested points exact.
Eigen::MatrixXd knot_positions(const Trajectory& tr) {
  Eigen::MatrixXd rows(tr.segments() + 1, tr.axes());
  for (int k = 0; k <= tr.segments(); ++k) {
    const int seg = std::min(k, tr.segments() - 1);
    for (int a = 0; a < tr.axes(); ++a) rows(k, a) = tr.state_in(seg, a, tr.knot(k)).p;
  }
  return rows;
}

// Moves segment k's polynomial (axis a) so that it starts exactly at p, and the one before so
// that it ends there: a correction of rounding size that makes the requested points exact.
void pin_knot(Trajectory& tr, int k, int a, double p) {
  if (k < tr.segments()) {
    double* c = tr.coefficients(k, a);
    c[0] = p;
  }
  if (k > 0) {
    double* c = tr.coefficients(k - 1, a);
    double end = 0.0;
    for (int i = poly::kCoefficients - 1; i >= 0; --i) end += c[i];
    c[0] += p - end;
  }
}

// Cube root of x > 0 by Newton's method from above (monotone, to the last bit). Not std::cbrt:
// the first call of a libm function in a process costs page faults and a lazy binding, 40 us on
// the test VM, a third of a cold point-to-point plan.
double cube_root(double x) {
  double y = std::max(1.0, x);
  for (int it = 0; it < 400; ++it) {
    const double next = (2.0 * y + x / (y * y)) / 3.0;
    if (!(next < y)) break;
    y = next;
  }
  return y;
}

// Largest (peak / limit)^(1/r) over all axes and derivatives: the factor by which all durations
// must be multiplied to make a rest-to-rest trajectory exactly tight.
double tight_scale(const std::vector<AxisExtrema>& ex, const Limits& limits) {
  double worst = 0.0, jerk = 0.0;
  for (std::size_t a = 0; a < ex.size(); ++a) {
    const AxisLimits& l = limits.axes[a];
    worst = std::max({worst, ex[a].velocity.max / l.v_max, ex[a].velocity.min / l.v_min,
                      std::sqrt(std::max(0.0, ex[a].acceleration.max / l.a_max)),
                      std::sqrt(std::max(0.0, ex[a].acceleration.min / l.a_min))});
    jerk = std::max({jerk, ex[a].jerk.max / l.j_max, ex[a].jerk.min / l.j_min});
  }
  if (!std::isfinite(jerk)) return jerk;
  return jerk > worst * worst * worst ? cube_root(jerk) : worst;
}

// Scales the timing to tightness with the exact extrema and checks the final trajectory's
// extrema against the limits. `real_knots` are the knots at the requested via points.
Result<Plan> finish_plan(Method method, Trajectory shape, const std::vector<int>& real_knots,
                         const Eigen::MatrixXd& via, const Limits& limits,
                         const PlanOptions& options, PlanSource source) {
  const int n = shape.segments();
  for (std::size_t i = 0; i < real_knots.size(); ++i) {
    for (int a = 0; a < shape.axes(); ++a) pin_knot(shape, real_knots[i], a, via(i, a));
  }
  // Multiplying every duration of a rest-to-rest move by a factor is an exact time scaling:
  // the coefficients in normalised time stay as they are, and every derivative r changes by
  // factor^-r. The averaged profiles never exceed their limits and usually touch one (a jerk
  // or acceleration plateau or a cruise longer than the ramp), so the laid-out timing is
  // mostly tight already; otherwise the scale makes it tight (shorter), and should rounding
  // leave a peak a few ulps above its limit, lengthens it by that. The exact extrema of the
  // final trajectory are its check.
  Trajectory traj = std::move(shape);
  std::vector<AxisExtrema> ex = extrema(traj);
  double scale = tight_scale(ex, limits);
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return Error{ErrorCode::kInfeasible, "internal: the S-curve layout has no finite peak"};
  }
  const double allowed = 1.0 + options.feasibility_tolerance / 12.0;  // r-th root of 1 + tol/4
  double lengthen = 1e-12;
  for (int attempt = 0; attempt < 8 && (scale > allowed || scale < 1.0 - 1e-9); ++attempt) {
    std::vector<double> durations(n);
    std::vector<int> degrees(n);
    for (int k = 0; k < n; ++k) {
      durations[k] = traj.segment_duration(k) * scale * (scale > 1.0 ? 1.0 + lengthen : 1.0);
      degrees[k] = traj.degree(k);
    }
    Trajectory scaled;
    scaled.reset(traj.axes(), durations, degrees);
    for (int k = 0; k < n; ++k) {
      for (int a = 0; a < traj.axes(); ++a) {
        std::copy_n(traj.coefficients(k, a), poly::kCoefficients, scaled.coefficients(k, a));
      }
    }
    traj = std::move(scaled);
    ex = extrema(traj);
    scale = tight_scale(ex, limits);
    lengthen *= 10.0;
  }
  // check_limits names the violated limit should the extrema still exceed the tolerance.
  if (Status s =
          scale <= allowed ? Status{} : check_limits(traj, limits, options.feasibility_tolerance);
      !s) {
    return Error{ErrorCode::kInfeasible,
                 "internal: the point-to-point plan fails its final check: " + s.message()};
  }
  Plan plan;
  plan.method = method;
  plan.via_points = knot_positions(traj);
  for (int k = 0; k <= n; ++k) {
    if (std::find(real_knots.begin(), real_knots.end(), k) == real_knots.end()) {
      plan.virtual_rows.push_back(k);
    }
  }
  for (std::size_t i = 0; i < real_knots.size(); ++i)
    plan.via_points.row(real_knots[i]) = via.row(i);
  plan.virtual_points = static_cast<int>(plan.virtual_rows.size());
  plan.durations.assign(traj.durations().begin(), traj.durations().end());
  plan.trajectory = std::move(traj);
  plan.evaluations = 0;  // no interpolation solve
  plan.cycle_first_segment = {0};
  plan.source = source;
  plan.metrics = compute_metrics(plan.trajectory, ex);
  return plan;
}

bool at_rest(const std::vector<double>& v, int axes) {
  if (v.empty()) return true;
  if (static_cast<int>(v.size()) != axes) return false;
  return std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
}

}  // namespace

bool is_point_to_point(const PlanRequest& r) {
  const int points = static_cast<int>(r.via_points.rows());
  const int axes = static_cast<int>(r.via_points.cols());
  if (points < 2 || points > 3 || axes < 1 || r.repetitions != 1) return false;
  if (!r.cycle_jerk.empty() || !r.cycle_velocity.empty() || !r.cycle_acceleration.empty()) {
    return false;
  }
  for (const BoundaryState* s : {&r.start, &r.end}) {
    if (!at_rest(s->velocity, axes) || !at_rest(s->acceleration, axes) || !at_rest(s->jerk, axes)) {
      return false;
    }
  }
  const PlanOptions& o = r.options;
  if (o.extra_virtual_points != 0) return false;
  if (!(o.feasibility_tolerance >= 0.0) || o.feasibility_tolerance > 1e-3) return false;
  if (!validate_limits(r.limits, axes) || !r.via_points.allFinite()) return false;
  for (int i = 1; i < points; ++i) {
    if ((r.via_points.row(i) - r.via_points.row(i - 1)).isZero(0.0)) return false;
  }
  return true;
}

Result<Plan> plan_point_to_point(const PlanRequest& r) {
  const int points = static_cast<int>(r.via_points.rows());
  const Eigen::RowVectorXd first = r.via_points.row(0), last = r.via_points.row(points - 1);
  const double ramp = r.options.jerk_ramp;

  if (points == 2) {
    if (auto layout = lay_out(first, last, r.limits, r.method, ramp)) {
      const double optimum = layout->optimum;
      auto plan = finish_plan(r.method, std::move(layout->shape), {0, layout->shape.segments()},
                              r.via_points, r.limits, r.options, PlanSource::kPointToPoint);
      if (plan) {
        plan.value().jerk_limited_optimum = optimum;
        return plan;
      }
    }
    // The construction cannot fail on a valid request (its tests say so); should it ever, the
    // search still plans the move, and Plan::source says which planner did.
    auto plan = plan_by_search(r);
    if (plan) {
      plan.value().jerk_limited_optimum =
          jerk_limited_optimum(std::span<const double>(first.data(), first.size()),
                               std::span<const double>(last.data(), last.size()), r.limits);
    }
    return plan;
  }

  // 3 points: through a middle point on the chord the move is the 2-point move's.
  const Eigen::RowVectorXd middle = r.via_points.row(1);
  const Eigen::RowVectorXd chord = last - first;
  int longest = 0;
  chord.cwiseAbs().maxCoeff(&longest);
  const double f = (middle[longest] - first[longest]) / chord[longest];
  const bool on_chord =
      f > 0.0 && f < 1.0 &&
      (middle - (first + f * chord)).cwiseAbs().maxCoeff() <= 1e-9 * chord.cwiseAbs().maxCoeff();
  if (on_chord) {
    auto layout = lay_out(first, last, r.limits, r.method, ramp, &middle);
    if (layout && layout->through_knot > 0) {
      const double optimum = layout->optimum;
      auto plan = finish_plan(r.method, std::move(layout->shape),
                              {0, layout->through_knot, layout->shape.segments()}, r.via_points,
                              r.limits, r.options, PlanSource::kPointToPoint);
      if (plan) {
        plan.value().jerk_limited_optimum = optimum;
        return plan;
      }
    }
  }

  // Otherwise the search, or a stop at the middle point if that is faster.
  Result<Plan> search = plan_by_search(r);
  auto a = lay_out(first, middle, r.limits, r.method, ramp);
  auto b = lay_out(middle, last, r.limits, r.method, ramp);
  if (!a || !b) return search;
  const Trajectory& ta = a->shape;
  const Trajectory& tb = b->shape;
  std::vector<double> durations;
  std::vector<int> degrees;
  for (const Trajectory* t : {&ta, &tb}) {
    for (int k = 0; k < t->segments(); ++k) durations.push_back(t->segment_duration(k));
  }
  fill_segment_degrees(r.method, static_cast<int>(durations.size()), degrees);
  Trajectory both;
  both.reset(ta.axes(), durations, degrees);
  for (int k = 0; k < both.segments(); ++k) {
    const bool in_a = k < ta.segments();
    const Trajectory& t = in_a ? ta : tb;
    const int kk = in_a ? k : k - ta.segments();
    for (int ax = 0; ax < both.axes(); ++ax) {
      std::copy_n(t.coefficients(kk, ax), poly::kCoefficients, both.coefficients(k, ax));
    }
  }
  auto stop = finish_plan(r.method, std::move(both), {0, ta.segments(), both.segments()},
                          r.via_points, r.limits, r.options, PlanSource::kStopAndGo);
  if (stop && (!search || stop.value().metrics.duration < search.value().metrics.duration)) {
    return stop;
  }
  return search;
}

}  // namespace gantry
