// Planner benchmarks (Google Benchmark) and, after them, the quality check: for every task of
// up to 8 via points and every method, a slow exhaustive multi-start search (a derivative-free
// search of the shape-and-scale objective from many random starts, each polished by SLSQP on the
// constrained formulation, long budgets) against the planner's answer. Pass --no-quality to run
// only the benchmarks, --quality-only to skip them, --point-to-point for the table of
// point-to-point moves by number of virtual via points (docs/planning.md) alone, --windowed [R]
// for the windowed-planning table of contour jobs (median of R runs, default 3), --growth for
// windowed 5455's growth table, --short-jobs [N] for kAuto's windowed estimate on N random short
// jobs, --auto-phases [R] for kAuto's time on the short tasks phase by phase, --windowed-budget
// [N] for an evaluation budget of kAuto's windowed search on pick-and-place and N random short
// jobs, --lookahead-estimate for the windowed mode's two estimates side by side.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <nlopt.hpp>
#include <random>
#include <string>
#include <vector>

#include "auto_phases.hpp"
#include "contour_jobs.hpp"
#include "exhaustive_search.hpp"
#include "gantry/planner.hpp"
#include "gantry/thread_pool.hpp"
#include "gantry/timing.hpp"
#include "planning/windowed.hpp"
#include "search_alternatives.hpp"
#include "short_jobs.hpp"
#include "task_csv.hpp"
#include "thread_cpu_time.hpp"
#include "windowed_budget.hpp"

namespace gantry {
namespace {

PlanRequest task_request(const std::string& name, Method m) {
  return bench::paper_task(GANTRY_TASKS_DIR, name, m);
}

// A reproducible job of n via points scattered over a 600 x 400 x 200 mm workspace.
PlanRequest random_request(int n, Method m, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, 600), uy(0, 400), uz(0, 200);
  PlanRequest r;
  r.method = m;
  r.via_points.resize(n, 3);
  for (int i = 0; i < n; ++i) r.via_points.row(i) << ux(rng), uy(rng), uz(rng);
  r.limits = Limits::symmetric(3, 225, 2400, 2400);
  return r;
}

void BM_PickAndPlace(benchmark::State& state) {
  const Method m = kAllMethods[state.range(0)];
  const PlanRequest r = task_request("pick_and_place", m);
  Result<Plan> p = plan_time_optimal(r);
  for (auto _ : state) {
    p = plan_time_optimal(r);
    benchmark::DoNotOptimize(p);
  }
  state.SetLabel(to_string(m));
  state.counters["total_s"] = p.value().metrics.duration;
  state.counters["evals"] = p.value().evaluations;
}
BENCHMARK(BM_PickAndPlace)
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// The same job with the exact Jacobian (the default) and with forward differences, side by side.
void BM_PickAndPlaceGradients(benchmark::State& state) {
  const Method m = kAllMethods[state.range(0)];
  const PlanRequest r = task_request("pick_and_place", m);
  const bool exact = state.range(1) != 0;
  planning::SearchVariants variants;
  if (!exact) variants.jacobian = &bench::forward_difference_jacobian();
  Result<Plan> p = bench::plan_with(r, variants);
  for (auto _ : state) {
    p = bench::plan_with(r, variants);
    benchmark::DoNotOptimize(p);
  }
  state.SetLabel(std::string(to_string(m)) + (exact ? " exact" : " forward differences"));
  state.counters["total_s"] = p.value().metrics.duration;
  state.counters["evals"] = p.value().evaluations;
}
BENCHMARK(BM_PickAndPlaceGradients)
    ->ArgsProduct({{0, 1, 2, 3}, {1, 0}})
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// Long jobs: the smoothed L-BFGS search (the default) and the coordinate descent it replaced,
// at the same evaluation budget, side by side.
void BM_LongJobSearch(benchmark::State& state) {
  const PlanRequest r =
      random_request(static_cast<int>(state.range(0)), kAllMethods[state.range(1)], 11);
  const bool smoothed = state.range(2) != 0;
  planning::SearchVariants variants;
  if (!smoothed) variants.long_job_search = &bench::coordinate_descent;
  Result<Plan> p = bench::plan_with(r, variants);
  for (auto _ : state) {
    p = bench::plan_with(r, variants);
    benchmark::DoNotOptimize(p);
  }
  state.SetLabel(std::string(to_string(r.method)) +
                 (smoothed ? " smoothed L-BFGS" : " coordinate descent"));
  state.counters["total_s"] = p.value().metrics.duration;
  state.counters["evals"] = p.value().evaluations;
}
BENCHMARK(BM_LongJobSearch)
    ->ArgsProduct({{100, 1000}, {0, 3}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

void BM_Growth5455(benchmark::State& state) {
  const PlanRequest r = random_request(static_cast<int>(state.range(0)), Method::k5455);
  Result<Plan> p = plan_time_optimal(r);
  for (auto _ : state) {
    p = plan_time_optimal(r);
    benchmark::DoNotOptimize(p);
  }
  state.counters["total_s"] = p.value().metrics.duration;
  state.counters["evals"] = p.value().evaluations;
  state.counters["slsqp"] =
      static_cast<int>(p.value().durations.size()) <= r.options.max_refined_segments ? 1 : 0;
}
BENCHMARK(BM_Growth5455)->RangeMultiplier(2)->Range(8, 2048)->Unit(benchmark::kMillisecond);

void BM_Via100And1000(benchmark::State& state) {
  const PlanRequest r = random_request(static_cast<int>(state.range(0)), Method::k5455, 11);
  Result<Plan> p = plan_time_optimal(r);
  for (auto _ : state) {
    p = plan_time_optimal(r);
    benchmark::DoNotOptimize(p);
  }
  state.counters["total_s"] = p.value().metrics.duration;
  state.counters["evals"] = p.value().evaluations;
}
BENCHMARK(BM_Via100And1000)
    ->Arg(100)
    ->Arg(1000)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

void quality_table() {
  struct Task {
    std::string name;
    PlanRequest base;
  };
  std::vector<Task> tasks;
  for (const char* n : {"pick_and_place", "triangle", "square"}) {
    tasks.push_back({n, task_request(n, Method::k5455)});
  }
  const double moves[4][3] = {{300, 200, 100}, {50, 0, 0}, {500, 0, 0}, {100, 100, 100}};
  for (const auto& mv : moves) {
    PlanRequest r;
    r.via_points.resize(2, 3);
    r.via_points << 0, 0, 0, mv[0], mv[1], mv[2];
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    char name[64];
    std::snprintf(name, sizeof name, "p2p (%g,%g,%g)", mv[0], mv[1], mv[2]);
    tasks.push_back({name, r});
  }
  std::printf("\n## Quality: planner vs exhaustive multi-start search\n\n");
  std::printf(
      "| task | method | planner [s] | planner evals | exhaustive best [s] | exhaustive evals"
      " | planner / best - 1 |\n|---|---|---|---|---|---|---|\n");
  for (const Task& t : tasks) {
    for (Method m : kAllMethods) {
      PlanRequest r = t.base;
      r.method = m;
      r.options.point_to_point = false;  // the search's quality, also for the 2-point moves
      const Result<Plan> p = plan_time_optimal(r);
      if (!p) {
        std::printf("| %s | %s | refused: %s | | | | |\n", t.name.c_str(), to_string(m),
                    p.error().message.c_str());
        continue;
      }
      int evals = 0;
      const double best = bench::exhaustive(r, 24, &evals);
      const double planner = p.value().metrics.duration;
      std::printf("| %s | %s | %.6f | %d | %.6f | %d | %+.4f %% |\n", t.name.c_str(), to_string(m),
                  planner, p.value().evaluations, best, evals, 100.0 * (planner / best - 1.0));
      std::fflush(stdout);
    }
  }
}

// Rest-to-rest point-to-point moves with the Table 2 limits against the jerk-discontinuous
// time-optimal durations of PEERS.md, by method and number of virtual via points (the
// method's minimum plus 0..6 extra), as the markdown table of docs/planning.md.
void point_to_point_table() {
  const double moves[4][4] = {{300, 200, 100, 1.945706},
                              {50, 0, 0, 0.873580},
                              {500, 0, 0, 2.834595},
                              {100, 100, 100, 1.100642}};
  std::printf("\n## Point-to-point: duration / jerk-discontinuous optimum\n\n");
  std::printf("| method | virtual via points |");
  for (const auto& mv : moves) std::printf(" (%g,%g,%g) %.4f s |", mv[0], mv[1], mv[2], mv[3]);
  std::printf(" planning [ms], longest |\n|---|---|---|---|---|---|---|\n");
  for (Method m : kAllMethods) {
    const int minimum = std::max(0, min_via_points(m) - 2);
    for (int extra = 0; extra <= 6; ++extra) {
      std::printf("| %s | %d%s |", to_string(m), minimum + extra, extra == 0 ? " (minimum)" : "");
      double longest = 0.0;
      for (const auto& mv : moves) {
        PlanRequest r;
        r.method = m;
        r.via_points.resize(2, 3);
        r.via_points << 0, 0, 0, mv[0], mv[1], mv[2];
        r.limits = Limits::symmetric(3, 225, 2400, 2400);
        r.options.extra_virtual_points = extra;
        r.options.point_to_point = false;  // the search, by number of virtual points
        const auto t0 = std::chrono::steady_clock::now();
        const Result<Plan> p = plan_time_optimal(r);
        longest = std::max(longest, std::chrono::duration<double, std::milli>(
                                        std::chrono::steady_clock::now() - t0)
                                        .count());
        if (p) {
          std::printf(" %.4f |", p.value().metrics.duration / mv[3]);
        } else {
          std::printf(" refused |");
        }
      }
      std::printf(" %.0f |\n", longest);
      std::fflush(stdout);
    }
  }
}

double plan_ms(const PlanRequest& r, Result<Plan>& out, int repeats) {
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    out = plan_time_optimal(r);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

// The contour set (contour_jobs.hpp), Table 2 limits, side by side in one run: the 434 plan,
// the global 5455 of the paper, windowed 5455 on one and on two threads, windowed 545: total
// time against 434's and the planning time (wall clock, median of `repeats`).
void windowed_table(int repeats) {
  ThreadPool pool(2);
  std::printf("\n## Windowed planning: total time / 434's, planning [ms] (median of %d)\n\n",
              repeats);
  std::printf(
      "| job | via points | 434 [s] | 434 planning | 5455 global | planning | 5455 windowed "
      "| planning, 1 thread | planning, 2 threads | windows | 545 windowed | planning |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const bench::ContourJob& job : bench::contour_jobs()) {
    PlanRequest r;
    r.via_points = job.via_points;
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.method = Method::k434;
    Result<Plan> p434 = Error{}, global = Error{}, windowed = Error{}, threaded = Error{},
                 w545 = Error{};
    const double m434 = plan_ms(r, p434, repeats);
    r.method = Method::k5455;
    r.options.windowing = PlanOptions::Windowing::kOff;
    const double mg = plan_ms(r, global, repeats);
    r.options.windowing = PlanOptions::Windowing::kOn;
    const double mw = plan_ms(r, windowed, repeats);
    r.options.executor = &pool;
    const double mt = plan_ms(r, threaded, repeats);
    r.options.executor = nullptr;
    r.method = Method::k545;
    const double m545 = plan_ms(r, w545, repeats);
    if (!p434 || !global || !windowed || !threaded || !w545) {
      std::printf("| %s | refused |\n", job.name.c_str());
      continue;
    }
    const double t = p434.value().metrics.duration;
    std::printf(
        "| %s | %d | %.2f | %.1f | %.3fx | %.1f | **%.3fx** | %.1f | %.1f | %d | %.3fx | %.1f |\n",
        job.name.c_str(), static_cast<int>(job.via_points.rows()), t, m434,
        global.value().metrics.duration / t, mg, windowed.value().metrics.duration / t, mw, mt,
        windowed.value().windows, w545.value().metrics.duration / t, m545);
    if (threaded.value().durations != windowed.value().durations) {
      std::printf("  (the two-thread plan differs from the one-thread plan: a bug)\n");
    }
    std::fflush(stdout);
  }
}

// The windowed mode's estimate in chunks of `chunk` segments against one global 434 plan, side
// by side on the contour set and random via points: the final windowed 5455 plan's total time
// over the 434 plan's, and the planning time (one run each, wall clock).
void chunked_estimate_table(int chunk) {
  std::printf("\n## Windowed 5455, the 434 estimate global or in chunks of %d segments\n\n", chunk);
  std::printf(
      "| job | via points | 434 [s] | windowed, global estimate | planning [ms] | windowed, "
      "chunked estimate | planning [ms] | chunked / global |\n|---|---|---|---|---|---|---|---|\n");
  std::vector<bench::ContourJob> jobs = bench::contour_jobs();
  for (int n : {2000, 5000}) {
    jobs.push_back({"random " + std::to_string(n), bench::random_points(n, 7)});
    jobs.push_back({"spiral " + std::to_string(n), bench::spiral(n)});
  }
  for (const bench::ContourJob& job : jobs) {
    PlanRequest r;
    r.via_points = job.via_points;
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.method = Method::k434;
    Result<Plan> p434 = plan_time_optimal(r);
    r.method = Method::k5455;
    r.options.windowing = PlanOptions::Windowing::kOn;
    Result<Plan> global = Error{}, chunked = Error{};
    const double mg = plan_ms(r, global, 1);
    r.options.estimate_chunk_segments = chunk;
    const double mc = plan_ms(r, chunked, 1);
    if (!p434 || !global || !chunked) {
      std::printf("| %s | refused |\n", job.name.c_str());
      continue;
    }
    const double t = p434.value().metrics.duration, g = global.value().metrics.duration,
                 c = chunked.value().metrics.duration;
    std::printf("| %s | %d | %.2f | %.4fx | %.1f | %.4fx | %.1f | %.4f |\n", job.name.c_str(),
                static_cast<int>(job.via_points.rows()), t, g / t, mg, c / t, mc, c / g);
    std::fflush(stdout);
  }
}

// The windowed mode's estimate, the 434 plan (kAuto's before) against the look-ahead one
// (lookahead_estimate.hpp), side by side on the contour set and longer jobs: the windowed 5455
// plan's total time over the 434 plan's, its evaluations (the estimate's included) and the CPU
// time of the planning thread (one run each). The look-ahead plan is also made on two threads
// and must be the same to the bit.
void lookahead_estimate_table() {
  ThreadPool pool(2);
  std::printf("\n## Windowed 5455 from the 434 plan or from the look-ahead estimate\n\n");
  std::printf(
      "| job | via points | 434 [s] | from the 434 plan | evaluations | CPU [ms] | from the "
      "look-ahead | evaluations | CPU [ms] | look-ahead / 434 plan |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<bench::ContourJob> jobs = bench::contour_jobs();
  for (int n : {2000, 5000}) {
    jobs.push_back({"random " + std::to_string(n), bench::random_points(n, 7)});
    jobs.push_back({"spiral " + std::to_string(n), bench::spiral(n)});
  }
  // The corner-heavy families longer (held out of the set).
  jobs.push_back({"letters at 1 mm", bench::letters(1.0)});
  jobs.push_back({"star at 1 mm", bench::star(1.0)});
  jobs.push_back({"raster 40 x 50", bench::raster(40, 50)});
  jobs.push_back({"rounded rectangle 2000", bench::rounded_rectangle(2000)});
  jobs.push_back({"letters at 0.25 mm", bench::letters(0.25)});
  jobs.push_back({"raster 100 x 50", bench::raster(100, 50)});
  jobs.push_back({"star at 0.25 mm", bench::star(0.25)});
  double worst = 0.0, log_sum = 0.0;
  int count = 0;
  for (const bench::ContourJob& job : jobs) {
    PlanRequest r;
    r.via_points = job.via_points;
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.method = Method::k434;
    Result<Plan> p434 = plan_time_optimal(r);
    r.method = Method::k5455;
    r.options.windowing = PlanOptions::Windowing::kOn;
    r.options.lookahead_estimate_segments = 0;
    double c0 = bench::thread_cpu_ms();
    Result<Plan> before = plan_time_optimal(r);
    const double cpu_before = bench::thread_cpu_ms() - c0;
    r.options.lookahead_estimate_segments = 1;
    c0 = bench::thread_cpu_ms();
    Result<Plan> now = plan_time_optimal(r);
    const double cpu_now = bench::thread_cpu_ms() - c0;
    r.options.executor = &pool;
    Result<Plan> threaded = plan_time_optimal(r);
    if (!p434 || !before || !now || !threaded) {
      std::printf("| %s | refused |\n", job.name.c_str());
      continue;
    }
    const double t = p434.value().metrics.duration, b = before.value().metrics.duration,
                 w = now.value().metrics.duration;
    worst = std::max(worst, w / t);
    log_sum += std::log(w / t);
    ++count;
    std::printf("| %s | %d | %.2f | %.4fx | %d | %.1f | **%.4fx** | %d | %.1f | %.4f |\n",
                job.name.c_str(), static_cast<int>(job.via_points.rows()), t, b / t,
                before.value().evaluations, cpu_before, w / t, now.value().evaluations, cpu_now,
                w / b);
    if (threaded.value().durations != now.value().durations) {
      std::printf("  (the two-thread plan differs from the one-thread plan: a bug)\n");
    }
    std::fflush(stdout);
  }
  if (count > 0) {
    std::printf("\nlook-ahead / 434: worst %.4fx, geometric mean %.4fx\n", worst,
                std::exp(log_sum / count));
  }
}

// Planning time of windowed 5455 on random via points, 8 ... GANTRY_GROWTH_MAX (default 1e5)
// points, one run each (the larger ones take seconds), one and two threads.
void growth_table() {
  const char* env = std::getenv("GANTRY_GROWTH_MAX");
  const int largest = env != nullptr ? std::atoi(env) : 100000;
  ThreadPool pool(2);
  std::printf("\n## Windowed 5455 growth (random via points, Table 2 limits)\n\n");
  std::printf(
      "| via points | planning, 1 thread [ms] | planning, 2 threads [ms] | evaluations | windows "
      "| total time [s] | global 5455 [s] (up to 2048) |\n|---|---|---|---|---|---|---|\n");
  for (int n = 8; n <= largest; n = n < 1000 ? n * 2 : (n == 1024 ? 10000 : n * 10)) {
    PlanRequest r;
    r.method = Method::k5455;
    r.via_points = bench::random_points(n, 7);
    r.limits = Limits::symmetric(3, 225, 2400, 2400);
    r.options.windowing = PlanOptions::Windowing::kOn;
    Result<Plan> one = Error{}, two = Error{}, global = Error{};
    const double m1 = plan_ms(r, one, 1);
    r.options.executor = &pool;
    const double m2 = plan_ms(r, two, 1);
    std::string g = "";
    if (n <= 2048) {
      r.options.executor = nullptr;
      r.options.windowing = PlanOptions::Windowing::kOff;
      global = plan_time_optimal(r);
      if (global) g = std::to_string(global.value().metrics.duration);
    }
    if (!one || !two) {
      std::printf("| %d | refused: %s |\n", n, (!one ? one : two).error().message.c_str());
      continue;
    }
    std::printf("| %d | %.1f | %.1f | %d | %d | %.1f | %s |\n", n, m1, m2, one.value().evaluations,
                one.value().windows, one.value().metrics.duration, g.c_str());
    std::fflush(stdout);
  }
}

using bench::thread_cpu_ms;

// kAuto on short jobs (7-23 segments, where it plans a job both ways and keeps the faster
// plan): the windowed search from the 434 estimate (kAuto's, "before") against the windowed
// search from the job's global plan (an alternative that saves the 434 plan, "now"), on `jobs`
// random rest-to-rest jobs of 8-24 via points with random asymmetric limits, 5455 and 545, side
// by side; and how often the windowed plan is the one kept. CPU time of this thread.
void short_jobs_table(int jobs) {
  std::mt19937 rng(bench::kShortJobsSeed);
  std::printf(
      "\n## kAuto on short jobs: windowed from the 434 estimate (before, kAuto's) or from the "
      "global plan (now, the alternative)\n\n| method | jobs | now better / same / worse | kAuto "
      "now / before: geomean, best, "
      "worst | windowed kept: before, now | planning before / now, median [ms] | p90 [ms] "
      "|\n|---|---|---|---|---|---|---|\n");
  for (Method m : {Method::k5455, Method::k545}) {
    int better = 0, same = 0, worse = 0, kept_before = 0, kept_now = 0, count = 0;
    double log_sum = 0.0, best = 1e9, worst = 0.0;
    std::vector<double> ms_before, ms_now;
    for (int i = 0; i < jobs; ++i) {
      const bench::ShortJob job = bench::random_short_job(rng);
      const Eigen::MatrixXd& via = job.via;
      const Limits& limits = job.limits;
      const int points = static_cast<int>(via.rows());
      const int axes = static_cast<int>(via.cols());
      PlanOptions options;
      const int segments = points - 1;
      if (!planning::windowing_pays(m, segments, {}, {}, options) ||
          !planning::windowed_search_refines(m, segments, axes, options)) {
        continue;
      }
      const int budget = options.max_evaluations;
      const double t0 = thread_cpu_ms();
      auto global = planning::plan_job(m, via, {}, {}, {}, limits, options, budget);
      const double t1 = thread_cpu_ms();
      if (!global) continue;
      const int left = budget - global.value().evaluations;
      auto before = planning::plan_windowed(m, via, {}, {}, limits, options, left);
      const double t2 = thread_cpu_ms();
      auto now = planning::plan_windowed(m, via, {}, {}, limits, options, left, global.value());
      const double t3 = thread_cpu_ms();
      const double tg = global.value().trajectory.duration();
      const double tb = before ? std::min(tg, before.value().job.trajectory.duration()) : tg;
      const double tn = now ? std::min(tg, now.value().job.trajectory.duration()) : tg;
      kept_before += tb < tg ? 1 : 0;
      kept_now += tn < tg ? 1 : 0;
      const double ratio = tn / tb;
      if (ratio < 1.0 - 1e-9) {
        ++better;
      } else if (ratio > 1.0 + 1e-9) {
        ++worse;
      } else {
        ++same;
      }
      log_sum += std::log(ratio);
      best = std::min(best, ratio);
      worst = std::max(worst, ratio);
      ms_before.push_back((t1 - t0) + (t2 - t1));
      ms_now.push_back((t1 - t0) + (t3 - t2));
      ++count;
    }
    if (count == 0) continue;
    std::sort(ms_before.begin(), ms_before.end());
    std::sort(ms_now.begin(), ms_now.end());
    const auto at = [](const std::vector<double>& v, double q) {
      return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
    };
    std::printf(
        "| %s | %d | %d / %d / %d | %.4f, %.4f, %.4f | %d, %d | %.2f / %.2f | %.2f / %.2f |\n",
        to_string(m), count, better, same, worse, std::exp(log_sum / count), best, worst,
        kept_before, kept_now, at(ms_before, 0.5), at(ms_now, 0.5), at(ms_before, 0.9),
        at(ms_now, 0.9));
    std::fflush(stdout);
  }
}

}  // namespace
}  // namespace gantry

int main(int argc, char** argv) {
  bool quality = true, benchmarks = true;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--no-quality") == 0) {
      quality = false;
    } else if (std::strcmp(argv[i], "--quality-only") == 0) {
      benchmarks = false;
    } else if (std::strcmp(argv[i], "--point-to-point") == 0) {
      gantry::point_to_point_table();
      return 0;
    } else if (std::strcmp(argv[i], "--windowed") == 0) {
      gantry::windowed_table(i + 1 < argc ? std::atoi(argv[i + 1]) : 3);
      return 0;
    } else if (std::strcmp(argv[i], "--short-jobs") == 0) {
      gantry::short_jobs_table(i + 1 < argc ? std::atoi(argv[i + 1]) : 200);
      return 0;
    } else if (std::strcmp(argv[i], "--chunked-estimate") == 0) {
      gantry::chunked_estimate_table(i + 1 < argc ? std::atoi(argv[i + 1]) : 256);
      return 0;
    } else if (std::strcmp(argv[i], "--lookahead-estimate") == 0) {
      gantry::lookahead_estimate_table();
      return 0;
    } else if (std::strcmp(argv[i], "--auto-phases") == 0) {
      const int repeats = i + 1 < argc ? std::atoi(argv[i + 1]) : 15;
      return gantry::bench::auto_phases_table(GANTRY_TASKS_DIR, repeats) ? 0 : 1;
    } else if (std::strcmp(argv[i], "--windowed-budget") == 0) {
      const int jobs = i + 1 < argc ? std::atoi(argv[i + 1]) : 60;
      gantry::bench::windowed_budget_table(GANTRY_TASKS_DIR, jobs, 7);
      return 0;
    } else if (std::strcmp(argv[i], "--growth") == 0) {
      gantry::growth_table();
      return 0;
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (benchmarks) benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (quality) gantry::quality_table();
  return 0;
}
