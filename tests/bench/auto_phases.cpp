// Where kAuto's planning time goes on a short job (docs/planning.md, "Planning time where the user
// meets it"): kAuto plans a short 5455 / 545 job globally and windowed and keeps the faster plan,
// and the windowed plan starts from a 434 plan of the same via points. This table times each of
// those phases apart, with the same budgets kAuto gives them, so that a change to one phase can
// be judged by its share of the whole: evaluations, CPU time of the first plan in the process
// (cold: first-touch page faults, cold caches) and the median of the following ones (warm), and
// the minor page faults of the first and of the last run. Only the table's first row is cold in
// the sense of a new process (`gantryctl plan`); later rows run code the rows above have touched.

#include "auto_phases.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "planning/plan_job.hpp"
#include "planning/windowed.hpp"
#include "task_csv.hpp"
#include "thread_cpu_time.hpp"

namespace gantry::bench {

namespace {

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return u.ru_minflt;
}

struct Phase {
  std::string name;
  // Runs the phase once; returns its evaluations (negative if it failed).
  std::function<int()> run;
};

struct Timing {
  int evaluations = 0;
  double cold_ms = 0.0, warm_ms = 0.0;
  long cold_faults = 0, warm_faults = 0;
};

Timing time_phase(const Phase& phase, int repeats) {
  Timing t;
  std::vector<double> warm;
  for (int i = 0; i <= repeats; ++i) {
    const long f0 = minor_faults();
    const double t0 = thread_cpu_ms();
    t.evaluations = phase.run();
    const double ms = thread_cpu_ms() - t0;
    const long faults = minor_faults() - f0;
    if (i == 0) {
      t.cold_ms = ms;
      t.cold_faults = faults;
    } else {
      warm.push_back(ms);
      t.warm_faults = faults;
    }
  }
  std::sort(warm.begin(), warm.end());
  t.warm_ms = warm.empty() ? t.cold_ms : warm[warm.size() / 2];
  return t;
}

}  // namespace

bool auto_phases_table(const std::string& tasks_dir, int repeats) {
  bool consistent = true;
  std::printf(
      "\n## kAuto on the paper's short tasks, phase by phase (CPU time of this thread; cold = the "
      "first run of that phase in the process)\n\n| task | method | phase | evaluations | cold "
      "[ms] | warm median [ms] | page faults cold / warm |\n|---|---|---|---|---|---|---|\n");
  for (const char* name : {"pick_and_place", "circle"}) {
    for (Method m : {Method::k5455, Method::k545}) {
      const PlanRequest r = paper_task(tasks_dir, name, m);
      const PlanOptions& o = r.options;
      const int segments = static_cast<int>(r.via_points.rows()) - 1;
      if (!planning::windowing_pays(m, segments, r.start, r.end, o)) continue;
      // The budgets kAuto gives its phases (planning/one_cycle.cpp, windowed.cpp): the windowed
      // search gets what the global one left, its 434 estimate a quarter of that.
      int left = o.max_evaluations;
      const std::vector<Phase> phases = {
          {"global search",
           [&] {
             auto p = planning::plan_job(m, r.via_points, {}, r.start, r.end, r.limits, o,
                                         o.max_evaluations);
             return p ? p.value().evaluations : -1;
           }},
          {"434 estimate (part of the windowed search)",
           [&] {
             auto p =
                 planning::plan_job(Method::k434, r.via_points, {}, {}, {}, r.limits, o, left / 4);
             return p ? p.value().evaluations : -1;
           }},
          {"windowed search",
           [&] {
             auto p = planning::plan_windowed(m, r.via_points, r.start, r.end, r.limits, o, left);
             return p ? p.value().job.evaluations : -1;
           }},
          {"kAuto, the whole plan",
           [&] {
             auto p = plan_time_optimal(r);
             return p ? p.value().evaluations : -1;
           }},
      };
      std::vector<int> evaluations;
      for (const Phase& phase : phases) {
        const Timing t = time_phase(phase, repeats);
        if (&phase == &phases.front()) left -= std::max(0, t.evaluations);
        evaluations.push_back(t.evaluations);
        std::printf("| %s | %s | %s | %d | %.3f | %.3f | %ld / %ld |\n", name, to_string(m),
                    phase.name.c_str(), t.evaluations, t.cold_ms, t.warm_ms, t.cold_faults,
                    t.warm_faults);
        std::fflush(stdout);
      }
      // The phases are kAuto's only if its plan cost the global and the windowed search.
      if (evaluations[0] < 0 || evaluations[2] < 0 ||
          evaluations[3] != evaluations[0] + evaluations[2]) {
        std::printf(
            "| %s | %s | kAuto's %d evaluations are not the global %d + the windowed %d: "
            "the phases above are not kAuto's |\n",
            name, to_string(m), evaluations[3], evaluations[0], evaluations[2]);
        consistent = false;
      }
    }
  }
  return consistent;
}

}  // namespace gantry::bench
