// Residual vibration end to end: every task of the paper comparison (docs/tasks/*.csv, Table 2
// limits) and two rest-to-rest moves, planned with each method, sampled at the drives' cycle and
// played into gantry-sim's axis model (its position loop carrying one lightly damped structural
// mode). The residual is what an operator sees after the motion: the peak of |measured position -
// final position| over five periods of the mode after the last setpoint, per axis. The
// rest-to-rest moves also get the jerk-limited optimum (the S-curve with jerk jumps that Ruckig
// returns, all axes on the slowest one's profile) as a baseline.
//
// Prints a markdown table (docs/vibration.md) and writes residual.csv into the output directory
// (first argument, default ./vibration_out) for scripts/plot_vibration.py.
//
// Options: --period-ms X (the cycle, default 1), --modes F1,F2,... (Hz, default 4,8),
// --damping Z (default 0.02), --band W (the band variant's half-width, default 0.1).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/s_curve.hpp"
#include "gantry/sampling.hpp"
#include "gantry/sim/axis_model.hpp"
#include "gantry/vibration.hpp"
#include "task_csv.hpp"

namespace {

using namespace gantry;

// The commanded position of every axis at every cycle, t = 0 first, the final position last.
struct Setpoints {
  double period = 0.001;
  int axes = 3;
  std::vector<std::vector<double>> p;  // p[axis][cycle]
};

Setpoints sample_trajectory(const Trajectory& traj, int axes, double period) {
  Setpoints s;
  s.period = period;
  s.axes = axes;
  const std::size_t n = sample_count(traj.duration(), period);
  std::vector<double> rows(n * sample_stride(axes));
  sample(traj, period, 0, rows);
  s.p.assign(static_cast<std::size_t>(axes), std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < axes; ++a)
      s.p[static_cast<std::size_t>(a)][i] = rows[i * sample_stride(axes) + 1 + 4 * a];
  return s;
}

// The S-curve baseline of a rest-to-rest move: the slowest axis's jerk-limited optimum, every
// axis on that profile scaled to its own displacement (a straight line, as the planner's moves).
Setpoints sample_s_curve(const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                         const Limits& limits, double period) {
  const int axes = static_cast<int>(from.size());
  int slowest = 0;
  SCurve slow{};
  for (int a = 0; a < axes; ++a) {
    const SCurve c = s_curve(to[a] - from[a], limits.axes[static_cast<std::size_t>(a)]);
    if (c.duration() > slow.duration()) {
      slow = c;
      slowest = a;
    }
  }
  Setpoints s;
  s.period = period;
  s.axes = axes;
  const double total = slow.duration();
  const std::size_t n = sample_count(total, period);
  s.p.assign(static_cast<std::size_t>(axes), std::vector<double>(n));
  const double d = to[slowest] - from[slowest];
  for (std::size_t i = 0; i < n; ++i) {
    const double fraction = jerk_profile_state(slow.phases, sample_time(i, total, period)).p / d;
    for (int a = 0; a < axes; ++a)
      s.p[static_cast<std::size_t>(a)][i] = from[a] + fraction * (to[a] - from[a]);
  }
  return s;
}

// Plays one axis's setpoints into the model (each held for one cycle, as a drive in cyclic
// synchronous position holds its target between SYNCs without interpolation) and returns the
// peak |measured - final| over five periods of the mode after the last setpoint [mm].
double residual(const std::vector<double>& p, double period, double mode_hz, double damping) {
  sim::AxisParams params;
  params.mode_hz = mode_hz;
  params.mode_damping = damping;
  params.initial_position_mm = p.front();
  sim::AxisModel model(params);
  const double dt = static_cast<double>(params.substep_ns) * 1e-9;
  const int substeps = std::max(1, static_cast<int>(std::lround(period / dt)));
  const double h = period / substeps;
  for (double target : p) {
    model.set_demand(target);
    for (int k = 0; k < substeps; ++k) model.step(h);
  }
  const double final_position = p.back();
  const int settle_steps = static_cast<int>(std::ceil(5.0 / mode_hz / h));
  double peak = 0.0;
  for (int k = 0; k < settle_steps; ++k) {
    model.step(h);
    peak = std::max(peak, std::abs(model.measured_position() - final_position));
  }
  return peak;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string cell;
  while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
  return v;
}

struct Case {
  std::string task;
  std::string method;
  double total_s = 0.0;
  Setpoints setpoints;
  Eigen::MatrixXd via_points;  // the job's own, to measure how far a shaped path passes them
  double planning_ms = 0.0;    // plan_time_optimal's wall time, in-process (0: not planned)
};

// An input shaper: impulses of these amplitudes (summing to 1) at these delays [s]. The shaped
// command is sum_i A_i p(t - t_i), a convex combination of delayed copies, so it stays within
// every limit the plan met; it rounds the corners between via points and lengthens the motion by
// the last delay. The classic three of the literature for a mode of damped period T_d:
// ZV (zero vibration), ZVD (zero vibration and derivative, robust to frequency error) and EI
// (extra-insensitive, 5 % vibration allowed at the design frequency, wider tolerance).
struct Shaper {
  const char* name;
  std::vector<double> amplitude, delay;
};

std::vector<Shaper> shapers(double hz, double zeta) {
  const double wd = 2.0 * std::numbers::pi * hz * std::sqrt(1.0 - zeta * zeta);
  const double td = 2.0 * std::numbers::pi / wd;
  const double k = std::exp(-zeta * std::numbers::pi / std::sqrt(1.0 - zeta * zeta));
  const double v = 0.05;  // EI: residual allowed at the design frequency
  return {
      {"ZV", {1.0 / (1.0 + k), k / (1.0 + k)}, {0.0, td / 2}},
      {"ZVD",
       {1.0 / ((1 + k) * (1 + k)), 2 * k / ((1 + k) * (1 + k)), k * k / ((1 + k) * (1 + k))},
       {0.0, td / 2, td}},
      {"EI", {(1 + v) / 4, (1 - v) / 2, (1 + v) / 4}, {0.0, td / 2, td}},
  };
}

// The setpoints passed through the shaper (delays between samples interpolated linearly; the
// command holds its first value before the start and its last after the end).
Setpoints shape(const Setpoints& in, const Shaper& sh) {
  Setpoints out = in;
  const std::size_t n = in.p.front().size();
  const auto extra = static_cast<std::size_t>(std::ceil(sh.delay.back() / in.period));
  for (int a = 0; a < in.axes; ++a) {
    const std::vector<double>& p = in.p[static_cast<std::size_t>(a)];
    auto at = [&](double i) {
      if (i <= 0.0) return p.front();
      if (i >= static_cast<double>(n - 1)) return p.back();
      const auto lo = static_cast<std::size_t>(i);
      const double f = i - static_cast<double>(lo);
      return (1.0 - f) * p[lo] + f * p[lo + 1];
    };
    std::vector<double>& q = out.p[static_cast<std::size_t>(a)];
    q.assign(n + extra, 0.0);
    for (std::size_t i = 0; i < q.size(); ++i) {
      for (std::size_t k = 0; k < sh.amplitude.size(); ++k)
        q[i] += sh.amplitude[k] * at(static_cast<double>(i) - sh.delay[k] / in.period);
    }
  }
  return out;
}

// The largest distance between an inner via point and the path's closest approach to it [mm],
// the path taken as straight between consecutive setpoints (so that the 1 ms grid itself, up to
// 0.1 mm apart at 225 mm/s, does not count as a deviation).
double via_point_deviation(const Setpoints& s, const Eigen::MatrixXd& via) {
  double worst = 0.0;
  const std::size_t n = s.p.front().size();
  for (Eigen::Index r = 1; r + 1 < via.rows(); ++r) {
    double closest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < n; ++i) {
      // Closest point of the chord from setpoint i to i + 1.
      double dd = 0.0, dv = 0.0;
      for (int a = 0; a < s.axes; ++a) {
        const auto& p = s.p[static_cast<std::size_t>(a)];
        const double d = p[i + 1] - p[i];
        dd += d * d;
        dv += d * (via(r, a) - p[i]);
      }
      const double f = dd > 0.0 ? std::clamp(dv / dd, 0.0, 1.0) : 0.0;
      double d2 = 0.0;
      for (int a = 0; a < s.axes; ++a) {
        const auto& p = s.p[static_cast<std::size_t>(a)];
        const double e = p[i] + f * (p[i + 1] - p[i]) - via(r, a);
        d2 += e * e;
      }
      closest = std::min(closest, d2);
    }
    worst = std::max(worst, std::sqrt(closest));
  }
  return worst;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out = "vibration_out";
  double period = 0.001;
  std::vector<double> modes = {4.0, 8.0};
  double damping = 0.02;
  double band = 0.1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "vibration_bench: %s needs a value\n", arg.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--period-ms") {
      period = std::stod(value()) * 1e-3;
    } else if (arg == "--modes") {
      modes = parse_list(value());
    } else if (arg == "--damping") {
      damping = std::stod(value());
    } else if (arg == "--band") {
      band = std::stod(value());
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr,
                   "usage: vibration_bench [OUT_DIR] [--period-ms X] [--modes F1,F2] "
                   "[--damping Z] [--band W]\n");
      return 2;
    } else {
      out = arg;
    }
  }
  if (period <= 0.0 || modes.empty() || damping < 0.0 || !(band > 0.0 && band < 0.5) ||
      std::any_of(modes.begin(), modes.end(), [](double f) { return !(f > 0.0); })) {
    std::fprintf(stderr,
                 "vibration_bench: the period and the modes must be > 0, damping >= 0, "
                 "the band within (0, 0.5)\n");
    return 2;
  }
  std::filesystem::create_directories(out);

  const Limits limits = Limits::symmetric(3, 225, 2400, 2400);
  std::vector<Case> cases;
  std::vector<std::string> refused;
  auto plan = [&](const std::string& task, const Eigen::MatrixXd& points, Method m,
                  PlanOptions::Windowing w, const std::string& label,
                  std::vector<VibrationMode> suppress = {}) {
    PlanRequest r;
    r.method = m;
    r.via_points = points;
    r.limits = limits;
    r.options.windowing = w;
    r.options.suppress_modes = std::move(suppress);
    const auto t0 = std::chrono::steady_clock::now();
    Result<Plan> p = plan_time_optimal(r);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!p) {
      std::fprintf(stderr, "%s %s: %s\n", task.c_str(), label.c_str(), p.error().message.c_str());
      // A robust or band plan may be refused (the price of its constraints): its rows say so.
      if (r.options.suppress_modes.empty() ||
          !(r.options.suppress_modes[0].robust || r.options.suppress_modes[0].band > 0.0)) {
        std::exit(1);
      }
      refused.push_back(task + " " + label);
      return;
    }
    cases.push_back({task, label, p.value().metrics.duration,
                     sample_trajectory(p.value().trajectory, 3, period), points, ms});
  };
  using W = PlanOptions::Windowing;
  auto suppressed_label = [](double f) {
    char label[64];
    std::snprintf(label, sizeof label, "5455 suppress %g Hz", f);
    return std::string(label);
  };
  auto robust_label = [](double f) {
    char label[64];
    std::snprintf(label, sizeof label, "5455 robust %g Hz", f);
    return std::string(label);
  };
  auto band_label = [](double f) {
    char label[64];
    std::snprintf(label, sizeof label, "5455 band %g Hz", f);
    return std::string(label);
  };
  // One plan per mode, each timed to suppress that mode alone; then the robust variant and the
  // band variant.
  auto plan_suppressed = [&](const std::string& task, const Eigen::MatrixXd& points) {
    for (double f : modes)
      plan(task, points, Method::k5455, W::kAuto, suppressed_label(f), {{f, damping, {}}});
    for (double f : modes)
      plan(task, points, Method::k5455, W::kAuto, robust_label(f), {{f, damping, {}, true}});
    for (double f : modes)
      plan(task, points, Method::k5455, W::kAuto, band_label(f), {{f, damping, {}, false, band}});
  };
  for (const char* task : {"pick_and_place", "triangle", "square", "circle"}) {
    const Eigen::MatrixXd points =
        bench::read_task_csv(std::string(GANTRY_TASKS_DIR) + "/" + task + ".csv");
    plan(task, points, Method::k434, W::kOff, "434");
    plan(task, points, Method::k445, W::kOff, "445");
    plan(task, points, Method::k545, W::kOff, "545");
    plan(task, points, Method::k5455, W::kOff, "5455");
    plan(task, points, Method::k5455, W::kAuto, "5455 default");
    plan_suppressed(task, points);
  }
  // Two rest-to-rest moves: a long diagonal one that reaches the velocity limit and a short one
  // that is all acceleration and jerk.
  const std::pair<const char*, Eigen::Vector3d> moves[] = {
      {"move_long", Eigen::Vector3d(400.0, 250.0, 60.0)},
      {"move_short", Eigen::Vector3d(15.0, 0.0, 5.0)}};
  for (const auto& [name, to] : moves) {
    Eigen::MatrixXd points(2, 3);
    points.row(0).setZero();
    points.row(1) = to.transpose();
    plan(name, points, Method::k434, W::kOff, "434");
    plan(name, points, Method::k5455, W::kAuto, "5455 default");
    plan_suppressed(name, points);
    Case c{name, "S-curve (jerk jumps)", 0.0,
           sample_s_curve(Eigen::Vector3d::Zero(), to, limits, period), points};
    c.total_s = jerk_limited_optimum(std::vector<double>{0, 0, 0},
                                     std::vector<double>{to[0], to[1], to[2]}, limits);
    cases.push_back(std::move(c));
  }

  FILE* csv = std::fopen((out / "residual.csv").c_str(), "w");
  if (csv == nullptr) {
    std::fprintf(stderr, "cannot write %s\n", (out / "residual.csv").c_str());
    return 1;
  }
  std::fprintf(csv, "task,method,total_s,mode_hz,damping,rx_um,ry_um,rz_um\n");
  std::printf(
      "Cycle %.3g ms, mode damping %.3g; residual [um] = peak |measured - final| over five "
      "periods after the last setpoint, axes x / y / z.\n\n",
      period * 1e3, damping);
  std::printf("| task | method | total [s] |");
  for (double f : modes) std::printf(" residual at %g Hz [um] |", f);
  std::printf("\n|---|---|---|");
  for (std::size_t k = 0; k < modes.size(); ++k) std::printf("---|");
  std::printf("\n");
  for (const Case& c : cases) {
    std::printf("| %s | %s | %.4f |", c.task.c_str(), c.method.c_str(), c.total_s);
    for (double f : modes) {
      double r[3];
      for (int a = 0; a < 3; ++a)
        r[a] = 1e3 * residual(c.setpoints.p[static_cast<std::size_t>(a)], period, f, damping);
      std::printf(" %.1f / %.1f / %.1f |", r[0], r[1], r[2]);
      std::fprintf(csv, "%s,%s,%.6f,%g,%g,%.4f,%.4f,%.4f\n", c.task.c_str(), c.method.c_str(),
                   c.total_s, f, damping, r[0], r[1], r[2]);
    }
    std::printf("\n");
  }
  std::fclose(csv);
  for (const std::string& r : refused)
    std::printf("\n%s: refused (no timing meets every constraint)\n", r.c_str());

  // Robustness: the plans that suppress a mode, played into a model whose mode is 5 and 10 %
  // lower or higher than the one they were planned for (input shapers are judged by the same
  // test).
  std::printf(
      "\nRobustness: worst axis residual [um] of the plans that suppress F, with the "
      "model's mode at 0.9 F, 0.95 F, F, 1.05 F and 1.1 F.\n\n");
  std::printf(
      "| task | plan | 0.9 F | 0.95 F | F | 1.05 F | 1.1 F |\n|---|---|---|---|---|---|---|\n");
  // The worst axis's residual [um] of `sp` with the model's mode at 0.9 F ... 1.1 F.
  auto print_detuned = [&](const Setpoints& sp, double f) {
    for (double factor : {0.9, 0.95, 1.0, 1.05, 1.1}) {
      double worst = 0.0;
      for (int a = 0; a < 3; ++a) {
        worst = std::max(
            worst, 1e3 * residual(sp.p[static_cast<std::size_t>(a)], period, factor * f, damping));
      }
      std::printf(" %.1f |", worst);
    }
  };
  for (const Case& c : cases) {
    for (double f : modes) {
      if (c.method != suppressed_label(f) && c.method != robust_label(f) &&
          c.method != band_label(f)) {
        continue;
      }
      std::printf("| %s | %s |", c.task.c_str(), c.method.c_str());
      print_detuned(c.setpoints, f);
      std::printf("\n");
    }
  }

  // Input shaping side by side: the default plan through ZV, ZVD and EI shapers designed for F,
  // against the plan timed to suppress F; the time, the residual with the mode at 0.9 F, F and
  // 1.1 F, and how far the path passes from the job's inner via points.
  std::printf(
      "\nAgainst input shaping: worst axis residual [um] with the model's mode at 0.9 F ... 1.1 "
      "F; deviation = largest distance between an inner via point and the path [mm].\n\n");
  std::printf(
      "| task | F [Hz] | plan | total [s] | planning [ms] | 0.9 F | 0.95 F | F | 1.05 F | 1.1 F "
      "| via point deviation [mm] |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  auto find = [&](const std::string& task, const std::string& method) -> const Case* {
    for (const Case& c : cases) {
      if (c.task == task && c.method == method) return &c;
    }
    return nullptr;
  };
  auto row = [&](const Case& c, double f, const std::string& label, const Setpoints& sp,
                 double total) {
    // A shaped plan's planning time is its default plan's (the shaping itself is a convolution).
    std::printf("| %s | %g | %s | %.4f | %.0f |", c.task.c_str(), f, label.c_str(), total,
                c.planning_ms);
    print_detuned(sp, f);
    std::printf(" %.3f |\n", via_point_deviation(sp, c.via_points));
  };
  std::vector<std::string> tasks;
  for (const Case& c : cases) {
    if (std::find(tasks.begin(), tasks.end(), c.task) == tasks.end()) tasks.push_back(c.task);
  }
  for (const std::string& task : tasks) {
    const Case* base = find(task, "5455 default");
    if (base == nullptr) continue;
    for (double f : modes) {
      if (const Case* timed = find(task, suppressed_label(f)))
        row(*timed, f, "timed (suppress)", timed->setpoints, timed->total_s);
      if (const Case* timed = find(task, robust_label(f)))
        row(*timed, f, "timed (robust)", timed->setpoints, timed->total_s);
      if (const Case* timed = find(task, band_label(f)))
        row(*timed, f, "timed (band)", timed->setpoints, timed->total_s);
      for (const Shaper& sh : shapers(f, damping)) {
        row(*base, f, std::string("default + ") + sh.name, shape(base->setpoints, sh),
            base->total_s + sh.delay.back());
      }
    }
  }
  return 0;
}
