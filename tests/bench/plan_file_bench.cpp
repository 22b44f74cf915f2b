// Plans one job from a CSV of via points (the task files' format) in this process and prints
// one markdown row: via points, planning time (wall and CPU of this thread and the pool's),
// evaluations, windows, the plan's total time. For long jobs beyond `gantryctl plan`'s job caps
// (65535 via points at most); run it under `/usr/bin/time -v` for the peak resident memory.
// With --repeat N it plans the job N more times in the same process and appends the median wall
// and CPU ms of those warm plans: the first plan's figures against them are the cold-start cost.
//
//   plan_file_bench P.csv [--method 5455] [--windowed on|off|auto] [--threads N]
//                         [--limits V,A,J] [--repeat N] [--estimate-chunk SEGMENTS]
//                         [--lookahead SEGMENTS]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/thread_pool.hpp"
#include "task_csv.hpp"

namespace {

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: plan_file_bench P.csv [--method M] [--windowed on|off|auto] "
                 "[--threads N] [--limits V,A,J] [--repeat N] [--estimate-chunk SEGMENTS] "
                 "[--lookahead SEGMENTS] [--search-chunk SEGMENTS]\n");
    return 2;
  }
  gantry::PlanRequest r;
  r.via_points = gantry::bench::read_task_csv(argv[1]);
  double v = 225, a = 2400, j = 2400;
  int threads = 1, repeat = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string key = argv[i], value = argv[i + 1];
    if (key == "--method") {
      r.method = value == "434"   ? gantry::Method::k434
                 : value == "445" ? gantry::Method::k445
                 : value == "545" ? gantry::Method::k545
                                  : gantry::Method::k5455;
    } else if (key == "--windowed") {
      r.options.windowing = value == "on"    ? gantry::PlanOptions::Windowing::kOn
                            : value == "off" ? gantry::PlanOptions::Windowing::kOff
                                             : gantry::PlanOptions::Windowing::kAuto;
    } else if (key == "--threads") {
      threads = std::atoi(value.c_str());
    } else if (key == "--estimate-chunk") {
      r.options.estimate_chunk_segments = std::atoi(value.c_str());
    } else if (key == "--search-chunk") {
      r.options.search_chunk_segments = std::atoi(value.c_str());
    } else if (key == "--lookahead") {
      r.options.lookahead_estimate_segments = std::atoi(value.c_str());
    } else if (key == "--repeat") {
      repeat = std::max(0, std::atoi(value.c_str()));
    } else if (key == "--limits") {
      if (std::sscanf(value.c_str(), "%lf,%lf,%lf", &v, &a, &j) != 3) return 2;
    } else {
      std::fprintf(stderr, "plan_file_bench: unknown option %s\n", key.c_str());
      return 2;
    }
  }
  r.limits = gantry::Limits::symmetric(static_cast<int>(r.via_points.cols()), v, a, j);
  gantry::ThreadPool pool(threads > 1 ? threads : 1);
  if (threads > 1) r.options.executor = &pool;
  const double cpu0 = process_cpu_ms();
  const auto t0 = std::chrono::steady_clock::now();
  gantry::Result<gantry::Plan> p = gantry::plan_time_optimal(r);
  const double wall =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = process_cpu_ms() - cpu0;
  if (!p) {
    std::printf("refused: %s\n", p.error().message.c_str());
    return 1;
  }
  std::printf("| %d | %.1f | %.1f | %d | %d | %.6f |", static_cast<int>(r.via_points.rows()), wall,
              cpu, p.value().evaluations, p.value().windows, p.value().metrics.duration);
  if (repeat > 0) {
    std::vector<double> walls, cpus;
    for (int k = 0; k < repeat; ++k) {
      const double c0 = process_cpu_ms();
      const auto w0 = std::chrono::steady_clock::now();
      (void)gantry::plan_time_optimal(r);
      walls.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count());
      cpus.push_back(process_cpu_ms() - c0);
    }
    std::sort(walls.begin(), walls.end());
    std::sort(cpus.begin(), cpus.end());
    std::printf(" %.3f | %.3f |", walls[walls.size() / 2], cpus[cpus.size() / 2]);
  }
  std::printf("\n");
  return 0;
}
