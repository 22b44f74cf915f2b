#include "mode_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <vector>

namespace gantry::cli {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// The linear part for one (sigma, w): c, A, B by least squares, and the residual y - model.
struct LinearFit {
  Eigen::Vector3d coef;
  Eigen::VectorXd residual;
};

LinearFit solve_linear(const Eigen::VectorXd& y, const Eigen::VectorXd& times, double sigma,
                       double w) {
  const Eigen::Index n = y.size();
  Eigen::MatrixXd m(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = times[i];
    const double e = std::exp(-sigma * t);
    m(i, 0) = 1.0;
    m(i, 1) = e * std::cos(w * t);
    m(i, 2) = e * std::sin(w * t);
  }
  LinearFit f;
  f.coef = m.colPivHouseholderQr().solve(y);
  f.residual = y - m * f.coef;
  return f;
}

}  // namespace

Result<ModeFit> fit_damped_mode(std::span<const double> samples, double dt,
                                const ModeFitOptions& o) {
  std::vector<double> times(samples.size());
  for (std::size_t i = 0; i < times.size(); ++i) times[i] = static_cast<double>(i) * dt;
  if (!(dt > 0.0)) times.clear();
  return fit_damped_mode(times, samples, o);
}

Result<ModeFit> fit_damped_mode(std::span<const double> sample_times,
                                std::span<const double> samples, const ModeFitOptions& o) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  if (sample_times.size() != samples.size() || n < 16) {
    return Error{ErrorCode::kBadInput,
                 "too few samples to fit a mode (" + std::to_string(n) + ", at least 16)"};
  }
  for (std::size_t i = 1; i < sample_times.size(); ++i) {
    if (!(sample_times[i] > sample_times[i - 1])) {
      return Error{ErrorCode::kBadInput,
                   "the sample times do not increase (sample " + std::to_string(i) + ")"};
    }
  }
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(samples.data(), n);
  // Times from the window's first sample: the amplitude is the one there.
  const Eigen::VectorXd times =
      Eigen::Map<const Eigen::VectorXd>(sample_times.data(), n).array() - sample_times.front();
  const double window = times[n - 1];
  // The grid's top: a quarter of the (mean) sample rate.
  const double dt = window / static_cast<double>(n - 1);
  // The grid: a frequency step of an eighth of the window's resolution finds the cost's valley,
  // which is about 1 / window wide.
  const double lo = std::max(o.min_hz, 1.0 / window);
  const double hi = std::min(o.max_hz, 0.25 / dt);
  if (!(lo < hi)) {
    std::ostringstream os;
    os << "the window (" << window << " s at " << dt * 1e3
       << " ms) leaves no frequency to search between " << o.min_hz << " and " << o.max_hz << " Hz";
    return Error{ErrorCode::kBadInput, os.str()};
  }
  const double df = 0.125 / window;
  double best_w = kTwoPi * lo, best_cost = INFINITY;
  for (double f = lo; f <= hi; f += df) {
    const double cost = solve_linear(y, times, 0.0, kTwoPi * f).residual.squaredNorm();
    if (cost < best_cost) {
      best_cost = cost;
      best_w = kTwoPi * f;
    }
  }
  // Levenberg-Marquardt on (sigma, w), the Jacobian of the residual by central differences.
  Eigen::Vector2d p(0.0, best_w);
  LinearFit fit = solve_linear(y, times, p[0], p[1]);
  double cost = fit.residual.squaredNorm();
  double lambda = 1e-3;
  bool converged = false;
  for (int it = 0; it < 100 && !converged; ++it) {
    Eigen::MatrixXd jac(n, 2);
    const double h[2] = {1e-6 * std::max(1.0, std::abs(p[1])), 1e-7 * std::max(1.0, p[1])};
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d a = p, b = p;
      a[k] += h[k];
      b[k] -= h[k];
      jac.col(k) = (solve_linear(y, times, a[0], a[1]).residual -
                    solve_linear(y, times, b[0], b[1]).residual) /
                   (2.0 * h[k]);
    }
    const Eigen::Matrix2d jtj = jac.transpose() * jac;
    const Eigen::Vector2d g = jac.transpose() * fit.residual;
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      Eigen::Matrix2d a = jtj;
      a.diagonal() *= 1.0 + lambda;
      const Eigen::Vector2d step = a.ldlt().solve(-g);
      const Eigen::Vector2d q = p + step;
      if (!(q[1] > 0.0)) {
        lambda *= 10.0;
        continue;
      }
      LinearFit next = solve_linear(y, times, q[0], q[1]);
      const double c = next.residual.squaredNorm();
      if (c < cost) {
        converged = cost - c <= 1e-12 * cost;
        p = q;
        fit = std::move(next);
        cost = c;
        lambda = std::max(lambda * 0.3, 1e-12);
        improved = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  ModeFit out;
  out.samples = static_cast<int>(n);
  out.offset = fit.coef[0];
  out.amplitude = std::hypot(fit.coef[1], fit.coef[2]);
  out.rms_misfit = std::sqrt(cost / static_cast<double>(n));
  const double sigma = p[0], wd = p[1];
  const double wn = std::hypot(wd, sigma);
  out.frequency_hz = wn / kTwoPi;
  out.damping = sigma / wn;
  std::ostringstream os;
  os.precision(4);
  if (sigma < 0.0) {
    os << "the oscillation found (" << out.frequency_hz << " Hz) grows over the window: not a "
       << "damped mode at rest (is the axis still moving, or another one driving it?)";
    return Error{ErrorCode::kBadInput, os.str()};
  }
  if (window * wd / kTwoPi < 2.0) {
    os << "the window (" << window << " s) holds fewer than two periods of the mode found ("
       << out.frequency_hz << " Hz): record longer at rest ([trace] settle_cycles)";
    return Error{ErrorCode::kBadInput, os.str()};
  }
  if (!(out.amplitude > 5.0 * out.rms_misfit)) {
    os << "no oscillation clearly above the misfit: amplitude " << out.amplitude << ", rms misfit "
       << out.rms_misfit << " (the move did not excite a mode on this axis?)";
    return Error{ErrorCode::kBadInput, os.str()};
  }
  return out;
}

}  // namespace gantry::cli
