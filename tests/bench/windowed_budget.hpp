#pragma once
// What an evaluation budget for kAuto's windowed search of short jobs saves and costs
// (windowed_budget.cpp): `planner_bench --windowed-budget [N]`.

#include <string>

namespace gantry::bench {

// Prints two markdown tables: pick-and-place (the paper's task in `tasks_dir`, 5455 and 545)
// and N random short jobs (short_jobs.hpp), each planned by kAuto with
// PlanOptions::max_windowed_refine_evaluations at several budgets against the converged search
// (budget 0): plan length, evaluations and planning CPU time. `repeats`: runs per
// pick-and-place row, its CPU time their median.
void windowed_budget_table(const std::string& tasks_dir, int jobs, int repeats);

}  // namespace gantry::bench
