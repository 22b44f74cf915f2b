// The residual vibration's closed form (vibration.hpp) against a numerical integration of the
// mode, and the vibration-aware timing (PlanOptions::suppress_modes) of global and windowed
// plans: residual within the tolerance, limits and via points exact, refusals with their reason.

#include "gantry/vibration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>

#include "contour_jobs.hpp"
#include "gantry/planner.hpp"
#include "task_csv.hpp"

namespace gantry {
namespace {

PlanRequest task(const std::string& name, Method m) {
  return bench::paper_task(GANTRY_TASKS_DIR, name, m);
}

// The mode q'' + 2 zeta w q' + w^2 q = -a(t) integrated by RK4 on a fine grid along the
// trajectory; returns the amplitude of the free oscillation at the end.
double integrated_residual(const Trajectory& traj, int axis, double hz, double zeta) {
  const double w = 2.0 * std::numbers::pi * hz;
  const double wd = w * std::sqrt(1.0 - zeta * zeta);
  double q = 0.0, qd = 0.0;
  const double end = traj.duration();
  const int steps = static_cast<int>(std::ceil(end / 2e-5));
  const double h = end / steps;
  auto acc = [&](double t) { return traj.state(axis, t).a; };
  for (int i = 0; i < steps; ++i) {
    const double t = i * h;
    auto f = [&](double tt, double x, double v, double& dx, double& dv) {
      dx = v;
      dv = -w * w * x - 2.0 * zeta * w * v - acc(tt);
    };
    double k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    f(t, q, qd, k1x, k1v);
    f(t + h / 2, q + h / 2 * k1x, qd + h / 2 * k1v, k2x, k2v);
    f(t + h / 2, q + h / 2 * k2x, qd + h / 2 * k2v, k3x, k3v);
    f(t + h, q + h * k3x, qd + h * k3v, k4x, k4v);
    q += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    qd += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
  return std::hypot(q, (qd + zeta * w * q) / wd);
}

TEST(Vibration, ClosedFormMatchesTheIntegratedMode) {
  for (Method m : {Method::k434, Method::k5455}) {
    PlanRequest r = task("pick_and_place", m);
    r.options.windowing = PlanOptions::Windowing::kOff;
    const Result<Plan> p = plan_time_optimal(r);
    ASSERT_TRUE(p) << p.error().message;
    for (double hz : {4.0, 8.0}) {
      for (int axis = 0; axis < 3; ++axis) {
        const double closed = residual_amplitude(p.value().trajectory, axis, hz, 0.02);
        const double integrated = integrated_residual(p.value().trajectory, axis, hz, 0.02);
        EXPECT_NEAR(closed, integrated, 1e-6 * std::max(1e-3, integrated))
            << to_string(m) << " axis " << axis << " at " << hz << " Hz";
      }
    }
  }
}

TEST(Vibration, ClosedFormHoldsOnShortSegments) {
  // The point-to-point construction's jerk ramps are segments of a few milliseconds: the
  // closed form takes its power series there.
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points.resize(2, 3);
  r.via_points << 0, 0, 0, 40, -10, 5;
  r.limits = Limits::symmetric(3, 225, 2400, 24000);
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  ASSERT_EQ(p.value().source, PlanSource::kPointToPoint);
  double shortest = 1e9;
  for (double d : p.value().durations) shortest = std::min(shortest, d);
  EXPECT_LT(shortest, 0.01);
  for (int axis = 0; axis < 3; ++axis) {
    const double closed = residual_amplitude(p.value().trajectory, axis, 6.0, 0.05);
    const double integrated = integrated_residual(p.value().trajectory, axis, 6.0, 0.05);
    EXPECT_NEAR(closed, integrated, 1e-6 * std::max(1e-3, integrated)) << "axis " << axis;
  }
}

// A plan of `r` that suppresses a 4 Hz mode (damping 0.02) on every axis: every predicted
// residual within 1 um and the closed form of the returned trajectory, the limits kept, and
// every given via point passed exactly, at a knot.
void expect_suppressed_within_limits(const PlanRequest& r, const Plan& plan) {
  ASSERT_EQ(plan.residuals.size(), 3u);
  for (const ModeResidual& m : plan.residuals) {
    EXPECT_LE(m.residual, 1e-3) << "axis " << m.axis;
    EXPECT_NEAR(m.residual, residual_amplitude(plan.trajectory, m.axis, 4.0, 0.02), 1e-12);
  }
  EXPECT_TRUE(check_limits(plan.trajectory, r.limits, 1e-9));
  int row = 0;
  for (int i = 0; i < plan.via_points.rows(); ++i) {
    if (std::find(plan.virtual_rows.begin(), plan.virtual_rows.end(), i) !=
        plan.virtual_rows.end()) {
      continue;
    }
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(plan.trajectory.state(a, plan.trajectory.knot(i)).p, r.via_points(row, a), 1e-9)
          << "via point " << row << " axis " << a;
    }
    ++row;
  }
  EXPECT_EQ(row, r.via_points.rows());
}

TEST(Vibration, SuppressedPlanMeetsTheToleranceWithinTheLimits) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.options.suppress_modes = {{4.0, 0.02, {}}};
  r.options.residual_tolerance = 1e-3;
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  const Plan& plan = p.value();
  expect_suppressed_within_limits(r, plan);
  EXPECT_GT(plan.time_optimal_duration, 0.0);
  EXPECT_NEAR(plan.metrics.duration, plan.trajectory.duration(), 1e-12);
  // The same request gives the same plan.
  const Result<Plan> again = plan_time_optimal(r);
  ASSERT_TRUE(again);
  EXPECT_EQ(again.value().durations, plan.durations);
}

// What windowed retiming rests on: the phasor of a motion is that of its pieces, each carried to
// the end by e^{lambda T} of what follows (vibration.hpp).
TEST(Vibration, PhasorsOfPiecesLaidEndToEndAddUp) {
  PlanRequest r = task("circle", Method::k5455);
  r.options.windowing = PlanOptions::Windowing::kOn;
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  ASSERT_GT(p.value().windows, 2);
  for (int axis = 0; axis < 3; ++axis) {
    std::complex<double> z = 0.0;
    Interpolator solver;
    Trajectory piece;
    for (int w = 0; w < p.value().windows; ++w) {
      ASSERT_TRUE(build_window(p.value(), w, solver, piece));
      z = std::exp(mode_pole(4.0, 0.02) * piece.duration()) * z +
          residual_phasor(piece, axis, 4.0, 0.02);
    }
    const std::complex<double> whole = residual_phasor(p.value().trajectory, axis, 4.0, 0.02);
    EXPECT_NEAR(std::abs(z - whole), 0.0, 1e-9 * std::max(1.0, std::abs(whole))) << axis;
    EXPECT_NEAR(std::abs(whole) / damped_angular_frequency(4.0, 0.02),
                residual_amplitude(p.value().trajectory, axis, 4.0, 0.02), 1e-15);
  }
}

// A job kAuto windows is retimed windowed (docs/vibration.md, "Windowed plans"): the residual
// within the tolerance, the limits and the via points kept, and faster than the global
// interpolation retimed (5.38 s against 5.83 s on the pick-and-place at 4 Hz); a plan kept as
// its timing only (lay_out false) gets the same timing and the same predicted residuals.
TEST(Vibration, AWindowedPlanIsRetimedInItsWindows) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.options.suppress_modes = {{4.0, 0.02, {}}};
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  const Plan& plan = p.value();
  EXPECT_STREQ(planning_mode(plan), "windowed");
  expect_suppressed_within_limits(r, plan);
  // The price against the time-optimal windowed plan, and against the global retiming.
  EXPECT_LE(plan.metrics.duration, 1.05 * plan.time_optimal_duration);
  PlanRequest global = r;
  global.options.windowing = PlanOptions::Windowing::kOff;
  const Result<Plan> g = plan_time_optimal(global);
  ASSERT_TRUE(g) << g.error().message;
  EXPECT_STREQ(planning_mode(g.value()), "global");
  EXPECT_LT(plan.metrics.duration, g.value().metrics.duration);

  PlanRequest timing_only = r;
  timing_only.options.lay_out = false;
  const Result<Plan> t = plan_time_optimal(timing_only);
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_FALSE(t.value().laid_out());
  EXPECT_EQ(t.value().durations, plan.durations);
  ASSERT_EQ(t.value().residuals.size(), plan.residuals.size());
  for (std::size_t k = 0; k < plan.residuals.size(); ++k) {
    EXPECT_NEAR(t.value().residuals[k].residual, plan.residuals[k].residual, 1e-12);
    EXPECT_NEAR(t.value().residuals[k].sensitivity, plan.residuals[k].sensitivity, 1e-9);
  }
}

// A long windowed job is retimed in its last windows only: the head's timing is the plan's
// without modes, to the bit.
TEST(Vibration, ALongJobIsRetimedInItsTail) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points = bench::rounded_rectangle(40);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  const Result<Plan> plain = plan_time_optimal(r);
  ASSERT_TRUE(plain) << plain.error().message;
  ASSERT_STREQ(planning_mode(plain.value()), "windowed");
  r.options.suppress_modes = {{4.0, 0.02, {}}};
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  const Plan& plan = p.value();
  ASSERT_STREQ(planning_mode(plan), "windowed");
  for (const ModeResidual& m : plan.residuals) EXPECT_LE(m.residual, 1e-3) << "axis " << m.axis;
  EXPECT_TRUE(check_limits(plan.trajectory, r.limits, 1e-9));
  ASSERT_EQ(plan.durations.size(), plain.value().durations.size());
  const int changed_from = static_cast<int>(
      std::mismatch(plan.durations.begin(), plan.durations.end(), plain.value().durations.begin())
          .first -
      plan.durations.begin());
  EXPECT_GT(changed_from, static_cast<int>(plan.durations.size()) / 2);
  EXPECT_LT(changed_from, static_cast<int>(plan.durations.size()));
  EXPECT_LE(plan.metrics.duration, 1.05 * plain.value().metrics.duration);
}

// The robust variant (docs/vibration.md): the residual's sensitivity to the frequency within its
// tolerance too, so that a mode a little off the given frequency is left nearly at rest.
TEST(Vibration, TheRobustVariantKeepsAFrequencyErrorSmall) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.options.suppress_modes = {{4.0, 0.02, {}}};
  const Result<Plan> plain = plan_time_optimal(r);
  ASSERT_TRUE(plain) << plain.error().message;
  r.options.suppress_modes = {{4.0, 0.02, {}, true}};
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  const Plan& plan = p.value();
  EXPECT_TRUE(check_limits(plan.trajectory, r.limits, 1e-9));
  ASSERT_EQ(plan.residuals.size(), 3u);
  for (const ModeResidual& m : plan.residuals) {
    EXPECT_LE(m.residual, r.options.residual_tolerance) << "axis " << m.axis;
    EXPECT_LE(m.sensitivity, r.options.sensitivity_tolerance) << "axis " << m.axis;
    EXPECT_NEAR(m.sensitivity,
                std::abs(residual_sensitivity(plan.trajectory, m.axis, 4.0, 0.02)) * 0.1, 1e-12);
  }
  // To first order a 2 % error would add at most 0.2 x the sensitivity (0.6 um), but the
  // residual of a 5 s motion is far from linear in the frequency (the phase of its first
  // accelerations turns by w T 0.02 = 3 rad): 4.5 um, against 17 um for the plain plan's notch
  // (docs/vibration.md measures 5 and 10 %).
  double worst_robust = 0.0, worst_plain = 0.0;
  for (double factor : {0.98, 1.02}) {
    for (int a = 0; a < 3; ++a) {
      worst_robust =
          std::max(worst_robust, residual_amplitude(plan.trajectory, a, factor * 4.0, 0.02));
      worst_plain = std::max(worst_plain,
                             residual_amplitude(plain.value().trajectory, a, factor * 4.0, 0.02));
    }
  }
  EXPECT_LT(worst_robust, 0.5 * worst_plain);
  // The price: more than the plain variant's, within 10 % of the time-optimal plan here.
  EXPECT_GT(plan.metrics.duration, plain.value().metrics.duration);
  EXPECT_LE(plan.metrics.duration, 1.1 * plan.time_optimal_duration);

  r.options.sensitivity_tolerance = -1.0;
  const Result<Plan> bad = plan_time_optimal(r);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("sensitivity tolerance"), std::string::npos);
}

// The band variant (docs/vibration.md): the residual itself within the sensitivity tolerance at
// frequencies across f (1 +- band), the edges included, as well as within the residual
// tolerance at f; checked on the plan's trajectory at the edges and between the probes.
TEST(Vibration, TheBandVariantHoldsTheResidualAcrossTheBand) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.options.suppress_modes = {{8.0, 0.02, {}, false, 0.1}};
  const Result<Plan> p = plan_time_optimal(r);
  ASSERT_TRUE(p) << p.error().message;
  const Plan& plan = p.value();
  EXPECT_TRUE(check_limits(plan.trajectory, r.limits, 1e-9));
  ASSERT_EQ(plan.residuals.size(), 3u);
  for (const ModeResidual& m : plan.residuals) {
    EXPECT_LE(m.residual, r.options.residual_tolerance) << "axis " << m.axis;
    EXPECT_LE(m.band_residual, r.options.sensitivity_tolerance) << "axis " << m.axis;
    double worst = 0.0;
    for (double factor : {0.9, 0.95, 1.05, 1.1}) {
      const double at = residual_amplitude(plan.trajectory, m.axis, factor * 8.0, 0.02);
      EXPECT_LE(at, r.options.sensitivity_tolerance) << "axis " << m.axis << " at " << factor;
      worst = std::max(worst, at);
    }
    EXPECT_NEAR(m.band_residual, worst, 1e-9) << "axis " << m.axis;
  }
  const std::vector<double> band = band_frequencies(r.options.suppress_modes[0]);
  const double expected[] = {7.2, 7.6, 8.4, 8.8};
  ASSERT_EQ(band.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_NEAR(band[k], expected[k], 1e-12);

  r.options.suppress_modes[0].band = 0.5;
  const Result<Plan> bad = plan_time_optimal(r);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("band must be within [0, 0.5)"), std::string::npos)
      << bad.error().message;
}

TEST(Vibration, RefusalsSayWhy) {
  PlanRequest r = task("pick_and_place", Method::k5455);
  r.options.suppress_modes = {{0.0, 0.02, {}}};
  Result<Plan> p = plan_time_optimal(r);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("frequency"), std::string::npos) << p.error().message;

  r.options.suppress_modes = {{4.0, 1.0, {}}};
  p = plan_time_optimal(r);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("damping"), std::string::npos) << p.error().message;

  r.options.suppress_modes = {{4.0, 0.02, {3}}};
  p = plan_time_optimal(r);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("axis 3"), std::string::npos) << p.error().message;

  r.options.suppress_modes = {{4.0, 0.02, {}}};
  r.options.residual_tolerance = 0.0;
  p = plan_time_optimal(r);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("tolerance"), std::string::npos) << p.error().message;

  r.options.residual_tolerance = 1e-3;
  r.end.velocity = {10.0, 0.0, 0.0};
  p = plan_time_optimal(r);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("ends at rest"), std::string::npos) << p.error().message;
}

}  // namespace
}  // namespace gantry
