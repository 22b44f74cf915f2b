#include "plan_output.hpp"

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>

#include "gantry/csv.hpp"
#include "gantry/interpolation.hpp"
#include "gantry/sampling.hpp"

namespace gantry::cli {

Status write_trajectory_csv(const Trajectory& traj, double period, const std::string& path) {
  std::ofstream f(path);
  if (!f) return {ErrorCode::kBadInput, path + ": cannot open for writing"};
  f << "t";
  for (int a = 0; a < traj.axes(); ++a) {
    const std::string n = axis_name(a);
    f << ',' << n << "_p," << n << "_v," << n << "_a," << n << "_j";
  }
  f << '\n';
  // Sampled in chunks through a fixed buffer, the same way the daemon feeds its ring.
  const std::size_t stride = sample_stride(traj.axes());
  std::vector<double> chunk(1024 * stride);
  std::size_t done = 0, got = 0;
  std::string line;
  while ((got = sample(traj, period, done, chunk)) > 0) {
    for (std::size_t r = 0; r < got; ++r) {
      line.clear();
      for (std::size_t c = 0; c < stride; ++c) {
        if (c) line += ',';
        line += format_number(chunk[r * stride + c]);
      }
      f << line << '\n';
    }
    done += got;
  }
  f.flush();
  if (!f) return {ErrorCode::kBadInput, path + ": write failed"};
  return {};
}

namespace {
nlohmann::json report_json(const PlanReport& r) {
  nlohmann::json j;
  j["method"] = to_string(r.method);
  j["durations"] = r.durations;
  j["total_time"] = r.metrics.duration;
  j["peak_velocity"] = r.metrics.peak_velocity;
  j["peak_acceleration"] = r.metrics.peak_acceleration;
  j["peak_jerk"] = r.metrics.peak_jerk;
  j["jerk_integral"] = r.metrics.jerk_integral_total;
  j["jerk_integral_per_axis"] = r.metrics.jerk_integral;
  j["planning_ms"] = r.planning_ms;
  j["planning_page_faults"] = r.planning_page_faults;
  j["via_points"] = r.via_points;
  j["segments"] = r.trajectory.segments();
  j["optimised"] = r.optimised;
  j["virtual_points"] = r.virtual_points;
  j["evaluations"] = r.evaluations;
  j["budget_exhausted"] = r.budget_exhausted;
  if (r.optimised) j["planner"] = to_string(r.source);
  // The price of continuous jerk: this plan's time over the jerk-limited optimum (Ruckig's).
  if (r.jerk_limited_optimum > 0.0) {
    j["jerk_limited_optimum"] = r.jerk_limited_optimum;
    j["optimum_ratio"] = r.metrics.duration / r.jerk_limited_optimum;
  } else {
    j["jerk_limited_optimum"] = nullptr;
    j["optimum_ratio"] = nullptr;
  }
  j["mode"] = r.mode;
  j["windows"] = r.windows;
  // Vibration-aware timing: the predicted residual per mode and axis [mm], its sensitivity (to
  // first order, its change with the frequency 10 % off [mm]), its largest residual across a band
  // mode's band [mm] (0 without a band), and the price of the suppression
  // (this plan's time over the time-optimal plan's).
  j["residuals"] = nlohmann::json::array();
  for (const ModeResidual& m : r.residuals) {
    j["residuals"].push_back({{"mode", m.mode},
                              {"frequency_hz", m.frequency_hz},
                              {"damping", m.damping},
                              {"axis", axis_name(m.axis)},
                              {"residual_mm", m.residual},
                              {"sensitivity_mm", m.sensitivity},
                              {"band_residual_mm", m.band_residual}});
  }
  if (r.time_optimal_duration > 0.0) {
    j["time_optimal_duration"] = r.time_optimal_duration;
    j["suppression_ratio"] = r.metrics.duration / r.time_optimal_duration;
  } else {
    j["time_optimal_duration"] = nullptr;
    j["suppression_ratio"] = nullptr;
  }
  return j;
}
}  // namespace

Status write_summary_json(const std::vector<PlanReport>& reports, const std::string& path) {
  std::ofstream f(path);
  if (!f) return {ErrorCode::kBadInput, path + ": cannot open for writing"};
  if (reports.size() == 1) {
    f << report_json(reports.front()).dump(2) << '\n';
  } else {
    nlohmann::json all;
    all["methods"] = nlohmann::json::array();
    for (const auto& r : reports) all["methods"].push_back(report_json(r));
    f << all.dump(2) << '\n';
  }
  if (!f) return {ErrorCode::kBadInput, path + ": write failed"};
  return {};
}

namespace {
std::string join(const std::vector<double>& v, int precision) {
  std::string s;
  char buf[64];
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.*f", i ? ", " : "", precision, v[i]);
    s += buf;
  }
  return s;
}
}  // namespace

void print_summary(const PlanReport& r, std::ostream& out) {
  const Metrics& m = r.metrics;
  out << "method " << to_string(r.method) << ": " << r.via_points << " via points";
  if (r.virtual_points) out << " + " << r.virtual_points << " virtual";
  out << ", " << r.trajectory.segments() << " segments, "
      << (r.optimised ? "time-optimal timing" : "durations as given");
  if (r.mode == "windowed") out << ", windowed (" << r.windows << " windows)";
  out << "\n";
  out << std::fixed << std::setprecision(6) << "  total time        " << m.duration << " s\n";
  out << "  peak v [mm/s]     " << join(m.peak_velocity, 3) << "\n";
  out << "  peak a [mm/s2]    " << join(m.peak_acceleration, 3) << "\n";
  out << "  peak j [mm/s3]    " << join(m.peak_jerk, 3) << "\n";
  out << std::setprecision(3) << "  jerk integral     " << m.jerk_integral_total
      << " mm2/s5 (sum over axes of the integral of j^2 dt)\n";
  if (r.jerk_limited_optimum > 0.0) {
    out << std::setprecision(6) << "  jerk-limited opt. " << r.jerk_limited_optimum
        << " s (discontinuous jerk); this plan " << std::setprecision(4)
        << m.duration / r.jerk_limited_optimum << " x\n";
  }
  for (const ModeResidual& res : r.residuals) {
    out << std::defaultfloat << std::setprecision(6) << "  residual " << res.frequency_hz
        << " Hz, damping " << res.damping << ", axis " << axis_name(res.axis) << ": " << std::fixed
        << std::setprecision(3) << res.residual * 1e3 << " um\n";
  }
  if (r.time_optimal_duration > 0.0) {
    out << std::fixed << std::setprecision(6) << "  time-optimal plan " << r.time_optimal_duration
        << " s without the mode suppression; this plan " << std::setprecision(4)
        << m.duration / r.time_optimal_duration << " x\n";
  }
  out << std::setprecision(3) << "  planning          " << r.planning_ms << " ms";
  if (r.optimised) {
    out << " (" << to_string(r.source) << "), " << r.evaluations << " evaluations";
  }
  if (r.budget_exhausted) out << " (budget exhausted: best feasible plan found so far)";
  out << "\n";
  out.unsetf(std::ios::floatfield);
}

void print_comparison(const std::vector<PlanReport>& reports, std::ostream& out) {
  out << "| method | total time [s] | peak v [mm/s] | peak a [mm/s2] | peak j [mm/s3] | "
         "jerk integral [mm2/s5] | virtual points | planning [ms] |\n";
  out << "|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& r : reports) {
    const Metrics& m = r.metrics;
    const std::string name =
        std::string(to_string(r.method)) + (r.mode == "windowed" ? " windowed" : "");
    std::snprintf(buf, sizeof buf, "| %s | %.4f | %s | %s | %s | %.4g | %d | %.3f |\n",
                  name.c_str(), m.duration, join(m.peak_velocity, 1).c_str(),
                  join(m.peak_acceleration, 1).c_str(), join(m.peak_jerk, 1).c_str(),
                  m.jerk_integral_total, r.virtual_points, r.planning_ms);
    out << buf;
  }
}

}  // namespace gantry::cli
