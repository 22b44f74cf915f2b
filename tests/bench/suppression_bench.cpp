// Vibration-aware timing of windowed plans against today's global retiming, side by side in one
// run (docs/vibration.md, "Windowed plans"): per job the default plan without modes, the plan with
// the mode suppressed as gantryctl plan makes it (kAuto: the windowed plan retimed in its last
// windows where the job is windowed), and the same with windowing off (the global interpolation,
// retimed as a whole). Prints per plan its total time, its price against the default plan, the
// worst predicted residual (the closed form of vibration.hpp) and the median planning time.
//
// Jobs: the paper's four tasks (docs/tasks/*.csv, Table 2 limits) and long contours of
// tests/support/contour_jobs.hpp. Options: --modes F1,F2 (Hz, default 4,8), --damping Z
// (default 0.02), --runs N (planning time medians, default 3).

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "contour_jobs.hpp"
#include "gantry/planner.hpp"
#include "gantry/vibration.hpp"
#include "task_csv.hpp"

namespace {

using namespace gantry;
using W = PlanOptions::Windowing;

struct Outcome {
  bool ok = false;
  std::string why;
  double total_s = 0.0, worst_um = 0.0, planning_ms = 0.0;
  const char* mode = "";
};

Outcome plan(const Eigen::MatrixXd& points, W windowing, std::vector<VibrationMode> modes,
             int runs) {
  PlanRequest r;
  r.method = Method::k5455;
  r.via_points = points;
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  r.options.windowing = windowing;
  r.options.suppress_modes = modes;
  Outcome o;
  std::vector<double> ms;
  for (int k = 0; k < runs; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    Result<Plan> p = plan_time_optimal(r);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!p) {
      o.why = p.error().message;
      return o;
    }
    o.ok = true;
    o.total_s = p.value().metrics.duration;
    o.mode = planning_mode(p.value());
    o.worst_um = 0.0;
    for (const ModeResidual& m : p.value().residuals) {
      o.worst_um = std::max(o.worst_um, m.residual * 1e3);
    }
  }
  std::sort(ms.begin(), ms.end());
  o.planning_ms = ms[ms.size() / 2];
  return o;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::stod(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<double> freqs = {4.0, 8.0};
  double damping = 0.02;
  int runs = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "usage: suppression_bench [--modes F1,F2] [--damping Z] [--runs N]\n");
      return 2;
    }
    if (arg == "--modes") {
      freqs = parse_list(argv[++i]);
    } else if (arg == "--damping") {
      damping = std::stod(argv[++i]);
    } else if (arg == "--runs") {
      runs = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: suppression_bench [--modes F1,F2] [--damping Z] [--runs N]\n");
      return 2;
    }
  }
  std::vector<std::pair<std::string, Eigen::MatrixXd>> jobs;
  for (const char* task : {"pick_and_place", "triangle", "square", "circle"}) {
    jobs.emplace_back(task,
                      bench::read_task_csv(std::string(GANTRY_TASKS_DIR) + "/" + task + ".csv"));
  }
  jobs.emplace_back("rounded_rectangle(60)", bench::rounded_rectangle(60));
  jobs.emplace_back("spiral(120)", bench::spiral(120));

  std::printf(
      "Mode damping %.3g; residual: the worst axis's predicted residual [um]; planning: median "
      "of %d runs [ms].\n\n",
      damping, runs);
  std::printf(
      "| job | mode | default [s] | suppressed, windowed where kAuto windows [s] | price | "
      "residual [um] | planning [ms] | suppressed, global [s] | price | residual [um] | "
      "planning [ms] |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, points] : jobs) {
    const Outcome plain = plan(points, W::kAuto, {}, runs);
    if (!plain.ok) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), plain.why.c_str());
      return 1;
    }
    for (double f : freqs) {
      const std::vector<VibrationMode> modes = {{f, damping, {}, false}};
      const Outcome win = plan(points, W::kAuto, modes, runs);
      const Outcome glob = plan(points, W::kOff, modes, runs);
      std::printf("| %s (%s, %.0f ms) | %g Hz | %.4f |", name.c_str(), plain.mode,
                  plain.planning_ms, f, plain.total_s);
      for (const Outcome* o : {&win, &glob}) {
        if (!o->ok) {
          std::printf(" refused | | | %.0f |", o->planning_ms);
          std::fprintf(stderr, "%s %g Hz: %s\n", name.c_str(), f, o->why.c_str());
          continue;
        }
        std::printf(" %.4f (%s) | %.3fx | %.2f | %.0f |", o->total_s, o->mode,
                    o->total_s / plain.total_s, o->worst_um, o->planning_ms);
      }
      std::printf("\n");
    }
  }
  return 0;
}
