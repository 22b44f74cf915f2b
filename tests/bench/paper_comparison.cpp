// The paper's comparison on this project's tasks (docs/tasks/*.csv, limits of the paper's
// Table 2): per task and method (the paper's global interpolations, then windowed 545 and 5455
// where the task has room for two windows) the total time, peak |v|, |a|, |j| per axis, the
// integral of the squared jerk and the planning time, printed as a markdown table. Writes
// summary.csv and one sampled trajectory per task and method (t, then p, v, a, j per axis, 1 ms
// period) into the output directory (first argument, default ./paper_comparison_out) for
// scripts/plot_comparison.py.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "gantry/planner.hpp"
#include "gantry/sampling.hpp"
#include "task_csv.hpp"

int main(int argc, char** argv) {
  using namespace gantry;
  const std::filesystem::path out = argc > 1 ? argv[1] : "paper_comparison_out";
  std::filesystem::create_directories(out);
  FILE* summary = std::fopen((out / "summary.csv").c_str(), "w");
  if (summary == nullptr) {
    std::fprintf(stderr, "cannot write %s\n", (out / "summary.csv").c_str());
    return 1;
  }
  std::fprintf(
      summary,
      "task,method,total_s,vx,vy,vz,ax,ay,az,jx,jy,jz,jerk_integral,plan_ms,evaluations\n");
  std::printf(
      "| task | method | total [s] | peak v x/y/z [mm/s] | peak a x/y/z [mm/s^2] | "
      "peak j x/y/z [mm/s^3] | int j^2 dt [mm^2/s^5] | planning [ms] |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  // The paper's four methods as the paper has them (one global interpolation), then the
  // windowed 545 and 5455 beside them where the task has room for two windows.
  struct Row {
    Method method;
    bool windowed;
  };
  const Row kinds[] = {{Method::k434, false},  {Method::k445, false}, {Method::k545, false},
                       {Method::k5455, false}, {Method::k545, true},  {Method::k5455, true}};
  for (const char* task : {"pick_and_place", "triangle", "square", "circle"}) {
    for (const Row& row : kinds) {
      const Method m = row.method;
      PlanRequest r;
      r.method = m;
      r.via_points = bench::read_task_csv(std::string(GANTRY_TASKS_DIR) + "/" + task + ".csv");
      r.limits = Limits::symmetric(3, 225, 2400, 2400);
      r.options.windowing =
          row.windowed ? PlanOptions::Windowing::kOn : PlanOptions::Windowing::kOff;
      const std::string label = std::string(to_string(m)) + (row.windowed ? " windowed" : "");
      const std::string file_label = std::string(to_string(m)) + (row.windowed ? "_windowed" : "");
      // Median planning time of 7 runs (the plan itself is the same every time).
      std::vector<double> ms;
      Result<Plan> p = plan_time_optimal(r);
      for (int i = 0; i < 7; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        p = plan_time_optimal(r);
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
      }
      std::sort(ms.begin(), ms.end());
      if (!p) {
        if (row.windowed) continue;  // no room for two windows: the global row stands
        std::printf("| %s | %s | refused: %s |\n", task, label.c_str(), p.error().message.c_str());
        continue;
      }
      const Metrics& mt = p.value().metrics;
      std::printf(
          "| %s | %s | %.4f | %.1f / %.1f / %.1f | %.0f / %.0f / %.0f | %.0f / %.0f / %.0f "
          "| %.4g | %.3f |\n",
          task, label.c_str(), mt.duration, mt.peak_velocity[0], mt.peak_velocity[1],
          mt.peak_velocity[2], mt.peak_acceleration[0], mt.peak_acceleration[1],
          mt.peak_acceleration[2], mt.peak_jerk[0], mt.peak_jerk[1], mt.peak_jerk[2],
          mt.jerk_integral_total, ms[ms.size() / 2]);
      std::fprintf(summary,
                   "%s,%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g,%d\n", task,
                   label.c_str(), mt.duration, mt.peak_velocity[0], mt.peak_velocity[1],
                   mt.peak_velocity[2], mt.peak_acceleration[0], mt.peak_acceleration[1],
                   mt.peak_acceleration[2], mt.peak_jerk[0], mt.peak_jerk[1], mt.peak_jerk[2],
                   mt.jerk_integral_total, ms[ms.size() / 2], p.value().evaluations);

      const Trajectory& tr = p.value().trajectory;
      const double period = 1e-3;
      const std::size_t n = sample_count(tr.duration(), period);
      std::vector<double> rows(n * sample_stride(tr.axes()));
      sample(tr, period, 0, rows);
      const std::string name = std::string(task) + "_" + file_label + ".csv";
      FILE* f = std::fopen((out / name).c_str(), "w");
      if (f == nullptr) continue;
      std::fprintf(f, "t");
      for (const char* ax : {"x", "y", "z"}) std::fprintf(f, ",p%s,v%s,a%s,j%s", ax, ax, ax, ax);
      std::fprintf(f, "\n");
      const std::size_t stride = sample_stride(tr.axes());
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t c = 0; c < stride; ++c) {
          std::fprintf(f, c == 0 ? "%.6f" : ",%.6f", rows[i * stride + c]);
        }
        std::fprintf(f, "\n");
      }
      // Knot times too, so the plots can mark the via points.
      std::fclose(f);
      FILE* k =
          std::fopen((out / (std::string(task) + "_" + file_label + "_knots.csv")).c_str(), "w");
      if (k != nullptr) {
        std::fprintf(k, "t\n");
        for (int s = 0; s <= tr.segments(); ++s) std::fprintf(k, "%.9f\n", tr.knot(s));
        std::fclose(k);
      }
    }
  }
  std::fclose(summary);
  return 0;
}
