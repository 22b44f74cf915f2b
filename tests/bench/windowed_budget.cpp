// An evaluation budget for the windowed search of short jobs, measured (docs/planning.md,
// "Short jobs' windowed search"). kAuto plans a short 5455 / 545 job globally and windowed; the
// windowed SLSQP is most of its time (pick-and-place 5455: about 80 of 181 evaluations and 80 %
// of the CPU time), and on pick-and-place it gains most of its ground early. Every point it
// evaluates is scaled to be exactly tight, so stopping it after B evaluations still gives a
// feasible plan: this table puts the plan's lengthening beside the planning time saved, for
// each B, against the converged search (B = 0, kAuto's default).

#include "windowed_budget.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "gantry/planner.hpp"
#include "planning/windowed.hpp"
#include "short_jobs.hpp"
#include "task_csv.hpp"
#include "thread_cpu_time.hpp"

namespace gantry::bench {

namespace {

constexpr int kBudgets[] = {0, 10, 15, 20, 30, 40, 60};

struct Run {
  double total = 0.0;  // plan length [s], 0 if refused
  int evaluations = 0;
  bool windowed = false;
  double cpu_ms = 0.0;
};

Run run(PlanRequest r, int budget) {
  r.options.max_windowed_refine_evaluations = budget;
  const double t0 = thread_cpu_ms();
  auto p = plan_time_optimal(r);
  Run out;
  out.cpu_ms = thread_cpu_ms() - t0;
  if (!p) return out;
  out.total = p.value().trajectory.duration();
  out.evaluations = p.value().evaluations;
  out.windowed = p.value().windows > 1;
  return out;
}

double at(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

void windowed_budget_table(const std::string& tasks_dir, int jobs, int repeats) {
  std::printf(
      "\n## A budget for kAuto's windowed search: pick-and-place (CPU time of this thread, "
      "median of %d warm runs)\n\n| method | windowed budget | total [s] | / converged | "
      "evaluations | plan kept | planning CPU [ms] |\n|---|---|---|---|---|---|---|\n",
      repeats);
  for (Method m : {Method::k5455, Method::k545}) {
    const PlanRequest r = paper_task(tasks_dir, "pick_and_place", m);
    double converged = 0.0;
    for (int b : kBudgets) {
      std::vector<double> ms;
      Run last;
      for (int i = 0; i <= repeats; ++i) {
        last = run(r, b);
        if (i > 0) ms.push_back(last.cpu_ms);  // the first run warms the caches
      }
      if (b == 0) converged = last.total;
      std::printf("| %s | %s | %.6f | %.5f | %d | %s | %.3f |\n", to_string(m),
                  b == 0 ? "none (converged)" : std::to_string(b).c_str(), last.total,
                  last.total / converged, last.evaluations, last.windowed ? "windowed" : "global",
                  at(ms, 0.5));
      std::fflush(stdout);
    }
  }

  std::printf(
      "\n## A budget for kAuto's windowed search: %d random short jobs (short_jobs.hpp; those "
      "kAuto plans both ways with SLSQP), against the converged search\n\n| method | windowed "
      "budget | jobs | kAuto / converged: geomean, worst | longer by > 0.1 %% / > 1 %% | "
      "windowed kept | evaluations median | planning CPU median / p90 [ms] "
      "|\n|---|---|---|---|---|---|---|---|\n",
      jobs);
  for (Method m : {Method::k5455, Method::k545}) {
    std::mt19937 rng(kShortJobsSeed);
    std::vector<PlanRequest> requests;
    for (int i = 0; i < jobs; ++i) {
      ShortJob job = random_short_job(rng);
      const int segments = static_cast<int>(job.via.rows()) - 1;
      const int axes = static_cast<int>(job.via.cols());
      PlanRequest r;
      r.method = m;
      r.via_points = std::move(job.via);
      r.limits = std::move(job.limits);
      if (!planning::windowing_pays(m, segments, r.start, r.end, r.options) ||
          !planning::windowed_search_refines(m, segments, axes, r.options)) {
        continue;
      }
      requests.push_back(std::move(r));
    }
    std::vector<double> converged;
    for (int b : kBudgets) {
      std::vector<double> ms, evaluations;
      double log_sum = 0.0, worst = 0.0;
      int count = 0, longer_small = 0, longer_large = 0, kept = 0;
      for (std::size_t i = 0; i < requests.size(); ++i) {
        const Run x = run(requests[i], b);
        if (b == 0) converged.push_back(x.total);
        if (x.total <= 0.0 || converged[i] <= 0.0) continue;
        const double ratio = x.total / converged[i];
        log_sum += std::log(ratio);
        worst = std::max(worst, ratio);
        longer_small += ratio > 1.001 ? 1 : 0;
        longer_large += ratio > 1.01 ? 1 : 0;
        kept += x.windowed ? 1 : 0;
        ms.push_back(x.cpu_ms);
        evaluations.push_back(x.evaluations);
        ++count;
      }
      if (count == 0) continue;
      std::printf("| %s | %s | %d | %.5f, %.5f | %d / %d | %d | %.0f | %.2f / %.2f |\n",
                  to_string(m), b == 0 ? "none (converged)" : std::to_string(b).c_str(), count,
                  std::exp(log_sum / count), worst, longer_small, longer_large, kept,
                  at(evaluations, 0.5), at(ms, 0.5), at(ms, 0.9));
      std::fflush(stdout);
    }
  }
}

}  // namespace gantry::bench
